pc_add_module(pipeline
  SOURCES content_hash.cc stage_runner.cc config_value.cc run_config.cc run_config_fields.cc
          run_pipeline.cc
          render_poses.cc report.cc report_html.cc report_coverage.cc
          synthetic_dataset.cc demo_scene.cc
  DEPS posecompass_util posecompass_io posecompass_image posecompass_candidates
       posecompass_ranking posecompass_eval posecompass_scene posecompass_render
       posecompass_observability posecompass_synth posecompass_geometry
       posecompass_regressor_common posecompass_align posecompass_reconstruct
       nlohmann_json::nlohmann_json spdlog::spdlog)

if(POSECOMPASS_BUILD_TESTS)
  pc_add_program(stage_runner_tool SOURCES stage_runner_tool.cc
    DEPS posecompass_pipeline posecompass_util)
endif()
pc_add_test(pipeline_test
  SOURCES content_hash_test.cc stage_runner_test.cc run_config_test.cc run_config_range_test.cc
          run_pipeline_test.cc run_units_test.cc demo_scene_test.cc reconstruct_stage_test.cc
          ../io/colmap_test_util.cc
  DEPS posecompass_pipeline posecompass_eval posecompass_geometry posecompass_image posecompass_io
       posecompass_ranking
       posecompass_scene posecompass_synth posecompass_observability posecompass_render
       posecompass_util)
if(TARGET pipeline_test)
  add_dependencies(pipeline_test stage_runner_tool)
  target_compile_definitions(pipeline_test PRIVATE
      POSECOMPASS_STAGE_RUNNER_TOOL="$<TARGET_FILE:stage_runner_tool>")
endif()
if(TARGET pipeline_test)
  target_compile_definitions(pipeline_test PRIVATE POSECOMPASS_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()
