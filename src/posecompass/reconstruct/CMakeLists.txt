# 3DGS reconstruction: the differentiable rasterizer, the training loop (Adam,
# density control, checkpoints) and what it starts from (views, initial points).
pc_add_module(reconstruct
  SOURCES raster.cc
  DEPS posecompass_geometry posecompass_image posecompass_scene posecompass_util
       Eigen3::Eigen TBB::tbb)
# The rasterizer's forward and backward must make the same float decisions.
target_compile_options(posecompass_reconstruct PRIVATE -ffp-contract=off)
pc_add_test(reconstruct_test
  SOURCES raster_test.cc ../render/reference_renderer.cc
  DEPS posecompass_reconstruct posecompass_render posecompass_geometry posecompass_image
       posecompass_scene posecompass_util)
