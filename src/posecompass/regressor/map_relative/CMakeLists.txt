# The map-relative regressor: a coordinate source (the scene-coordinate
# network or the patch index), the frame refinement (frame_matcher.h) and the
# scene-agnostic pose head (map_network.h). libtorch stays behind map_regressor.h.
pc_add_module(regressor_map_relative
  SOURCES map_network.cc frame_set.cc frame_matcher.cc patch_index.cc frame_refiner.cc
          coordinate_source.cc map_regressor.cc map_store.cc
  DEPS posecompass_regressor_common posecompass_geometry posecompass_pnp posecompass_synth
       posecompass_util
       nlohmann_json::nlohmann_json TBB::tbb ${TORCH_LIBRARIES})
# The image kind only to check that it refuses map-relative files.
pc_add_test(regressor_map_relative_test
  SOURCES map_regressor_test.cc patch_index_test.cc map_store_test.cc frame_set_test.cc
  DEPS posecompass_regressor_map_relative posecompass_regressor_image posecompass_regressor_common
       posecompass_synth posecompass_util)
pc_test_cost(19 MapPoseHead.ShortPretrainingLearnsOnHeldOutScenes)
# The head written before HeadRounds (models/map_head_rooms.pt) must still load.
target_compile_definitions(regressor_map_relative_test PRIVATE POSECOMPASS_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
pc_test_cost(19 MapPoseHead.ShortPretrainingReachesItsErrorOnEveryKind)
