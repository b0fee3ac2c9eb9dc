# 3DGS reconstruction: the differentiable rasterizer, the training loop (Adam,
# density control, checkpoints) and what it starts from (views, initial points).
pc_add_module(reconstruct
  SOURCES raster.cc trainer.cc views.cc init_mode.cc
  DEPS posecompass_geometry posecompass_image posecompass_io posecompass_scene posecompass_util
       Eigen3::Eigen TBB::tbb nanoflann::nanoflann fmt::fmt spdlog::spdlog)
# The rasterizer's forward and backward must make the same decisions.
target_compile_options(posecompass_reconstruct PRIVATE -ffp-contract=off)
# Both tests borrow the render folder's double-precision reference renderer, a
# test source that no library holds; reconstruct_test also the io module's
# COLMAP model fixtures.
pc_add_test(reconstruct_test
  SOURCES raster_test.cc trainer_test.cc views_test.cc ../render/reference_renderer.cc
          ../io/colmap_test_util.cc
  DEPS posecompass_reconstruct posecompass_render posecompass_geometry posecompass_io
       posecompass_scene posecompass_util)
# The libtorch-autograd reference renderer (torch_reference_render.cc): a
# gradient oracle for the rasterizer's hand-written backward pass.
pc_add_test(reconstruct_torch_test
  SOURCES torch_reference_render.cc torch_reference_test.cc raster_torch_test.cc
          ../render/reference_renderer.cc
  DEPS posecompass_reconstruct posecompass_render posecompass_scene posecompass_geometry
       posecompass_util ${TORCH_LIBRARIES})
