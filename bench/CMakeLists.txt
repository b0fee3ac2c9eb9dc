# Google Benchmark programs: each prints the figures the README quotes.
# DEPS as in cmake/PoseCompassModule.cmake: exactly the modules each includes.
function(pc_add_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  pc_add_program(${name} SOURCES ${ARG_SOURCES} DEPS ${ARG_DEPS} benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE POSECOMPASS_SHARED_DATA="${POSECOMPASS_SHARED_DATA}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
endfunction()

pc_add_bench(ranking_bench SOURCES ranking_bench.cc
  DEPS posecompass_ranking posecompass_candidates posecompass_synth)
if(TARGET posecompass_image)
  pc_add_bench(image_bench SOURCES image_bench.cc DEPS posecompass_image posecompass_util TBB::tbb)
endif()
if(TARGET posecompass_render AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/render_bench.cc)
  pc_add_bench(render_bench SOURCES render_bench.cc
    DEPS posecompass_render posecompass_scene posecompass_io posecompass_util)
endif()
if(TARGET posecompass_scene)
  pc_add_bench(scene_bench SOURCES scene_bench.cc DEPS posecompass_scene)
endif()
if(TARGET posecompass_observability)
  pc_add_bench(observability_bench SOURCES observability_bench.cc
    DEPS posecompass_observability posecompass_candidates posecompass_scene posecompass_io)
endif()
if(TARGET posecompass_regressor)
  pc_add_bench(regressor_bench SOURCES regressor_bench.cc
    DEPS posecompass_regressor_image posecompass_regressor_common posecompass_image
         posecompass_util)
endif()
if(TARGET posecompass_pipeline)
  pc_add_bench(pipeline_bench SOURCES pipeline_bench.cc DEPS posecompass_pipeline posecompass_util)
endif()
pc_add_bench(coordinate_maps_bench SOURCES coordinate_maps_bench.cc DEPS posecompass_synth)
if(TARGET posecompass_regressor)
  pc_add_program(coordinate_network_bench SOURCES coordinate_network_bench.cc
    DEPS posecompass_regressor posecompass_regressor_common posecompass_pnp posecompass_eval posecompass_io posecompass_scene
      posecompass_geometry posecompass_util CLI11::CLI11 spdlog::spdlog)
  set_target_properties(coordinate_network_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
endif()
if(TARGET posecompass_reconstruct)
  pc_add_bench(reconstruct_bench SOURCES reconstruct_bench.cc
    DEPS posecompass_reconstruct posecompass_io posecompass_scene)
endif()
