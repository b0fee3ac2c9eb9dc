# Google Benchmark programs: each prints the figures the README quotes.
function(pc_add_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_compile_options(${name} PRIVATE ${POSECOMPASS_WARNINGS})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE POSECOMPASS_SHARED_DATA="${POSECOMPASS_SHARED_DATA}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
endfunction()

pc_add_bench(ranking_bench SOURCES ranking_bench.cc
  DEPS posecompass_ranking posecompass_candidates posecompass_synth)
if(TARGET posecompass_image)
  pc_add_bench(image_bench SOURCES image_bench.cc DEPS posecompass_image)
endif()
if(TARGET posecompass_render AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/render_bench.cc)
  pc_add_bench(render_bench SOURCES render_bench.cc
    DEPS posecompass_render posecompass_scene posecompass_io)
endif()
if(TARGET posecompass_scene)
  pc_add_bench(scene_bench SOURCES scene_bench.cc DEPS posecompass_scene)
endif()
if(TARGET posecompass_observability)
  pc_add_bench(observability_bench SOURCES observability_bench.cc
    DEPS posecompass_observability posecompass_candidates posecompass_scene posecompass_io)
endif()
if(TARGET posecompass_regressor)
  pc_add_bench(regressor_bench SOURCES regressor_bench.cc DEPS posecompass_regressor)
endif()
