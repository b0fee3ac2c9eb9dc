pc_add_module(render
  SOURCES prepared_scene.cc projection.cc sort_tiles.cc blend.cc renderer.cc
  DEPS posecompass_geometry posecompass_image posecompass_scene posecompass_util Eigen3::Eigen TBB::tbb)
# Fused multiply-adds only where the kernels ask for them, so every kernel
# (scalar, AVX2, AVX-512) computes each pixel with the same roundings.
target_compile_options(posecompass_render PRIVATE -ffp-contract=off -fno-math-errno)
pc_add_test(render_test
  SOURCES simd_test.cc sort_tiles_test.cc renderer_test.cc analytic_test.cc reference_test.cc
          real_data_test.cc
          reference_renderer.cc render_test_util.cc
  DEPS posecompass_render posecompass_geometry posecompass_image posecompass_io posecompass_scene
       posecompass_util)
