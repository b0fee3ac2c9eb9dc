# libtorch is included only by network.cc, pose_regressor.cc and the test that
# writes TorchScript modules; every other file sees the plain interface of
# pose_regressor.h.
pc_add_module(regressor
  SOURCES regressor_options.cc image_cache.cc dataset_images.cc network.cc pose_regressor.cc
          out_of_fold.cc toy_scene.cc map_network.cc frame_matcher.cc patch_index.cc map_regressor.cc any_regressor.cc
  DEPS posecompass_io posecompass_image posecompass_geometry posecompass_pnp posecompass_render posecompass_scene
       posecompass_synth posecompass_util
       nlohmann_json::nlohmann_json TBB::tbb ${TORCH_LIBRARIES})
pc_add_test(regressor_test
  SOURCES regressor_test.cc image_cache_test.cc map_regressor_test.cc
  DEPS posecompass_regressor posecompass_image posecompass_synth posecompass_util)
target_compile_definitions(posecompass_regressor PRIVATE POSECOMPASS_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
