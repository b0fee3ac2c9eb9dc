# The libtorch-autograd reference renderer (torch_reference_render.cc) and its
# test: a gradient oracle for the reconstruction's hand-written backward pass.
# It borrows the render folder's double-precision reference renderer, a test
# source that no library holds.
pc_add_test(reconstruct_torch_test
  SOURCES torch_reference_render.cc torch_reference_test.cc ../render/reference_renderer.cc
  DEPS posecompass_render posecompass_scene posecompass_geometry posecompass_util
       ${TORCH_LIBRARIES})
