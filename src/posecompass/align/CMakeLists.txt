# libtorch is included only by neural_alignment.cc and its test.
pc_add_module(align
  SOURCES colour_transfer.cc neural_alignment.cc align_method.cc align_renders.cc
  DEPS posecompass_regressor_common posecompass_render posecompass_scene posecompass_ranking posecompass_io
       posecompass_image posecompass_geometry posecompass_util nlohmann_json::nlohmann_json TBB::tbb
       ${TORCH_LIBRARIES})
pc_add_test(align_test
  SOURCES colour_transfer_test.cc neural_alignment_test.cc align_renders_test.cc
  DEPS posecompass_align posecompass_regressor_common posecompass_render posecompass_scene posecompass_io
       posecompass_image posecompass_synth posecompass_util)
