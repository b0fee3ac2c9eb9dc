# Every command lives in its own *_command.cc and registers itself; they are
# compiled once into an object library shared by the binary and the CLI tests.
file(GLOB POSECOMPASS_COMMAND_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/*_command.cc)
set(POSECOMPASS_SKIP_COMMANDS "" CACHE STRING "Command sources (e.g. render_command.cc) to leave out")
foreach(skipped IN LISTS POSECOMPASS_SKIP_COMMANDS)
  list(FILTER POSECOMPASS_COMMAND_SOURCES EXCLUDE REGEX "/${skipped}$")
endforeach()
# The modules the commands and the CLI tests include, less any left out with
# POSECOMPASS_SKIP_MODULES (skip their commands too).
function(pc_present_modules out)
  set(present "")
  foreach(module IN LISTS ARGN)
    if(TARGET posecompass_${module})
      list(APPEND present posecompass_${module})
    endif()
  endforeach()
  set(${out} ${present} PARENT_SCOPE)
endfunction()
pc_present_modules(POSECOMPASS_CLI_DEPS
  align candidates eval experiment geometry image io observability pipeline ranking reconstruct
  regressor regressor_common regressor_image regressor_map_relative render scene util)
pc_add_module(cli OBJECT
  SOURCES command_registry.cc cli_common.cc ${POSECOMPASS_COMMAND_SOURCES}
  DEPS ${POSECOMPASS_CLI_DEPS} CLI11::CLI11 spdlog::spdlog)

pc_add_program(posecompass SOURCES main.cc DEPS posecompass_cli)
set_target_properties(posecompass PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

file(GLOB POSECOMPASS_CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
foreach(skipped IN LISTS POSECOMPASS_SKIP_COMMANDS)
  string(REPLACE ".cc" "_test.cc" skipped_test ${skipped})
  list(FILTER POSECOMPASS_CLI_TESTS EXCLUDE REGEX "/${skipped_test}$")
endforeach()
if(POSECOMPASS_CLI_TESTS)
  pc_present_modules(POSECOMPASS_CLI_TEST_DEPS
    cli geometry image io pipeline ranking regressor regressor_common regressor_image
    regressor_map_relative scene synth util)
  # The io module's COLMAP model fixtures (a test source no library holds).
  pc_add_test(cli_test SOURCES ${POSECOMPASS_CLI_TESTS} ../io/colmap_test_util.cc
              DEPS ${POSECOMPASS_CLI_TEST_DEPS})
  if(TARGET cli_test)
    # The killed-run test starts the binary as a process of its own.
    add_dependencies(cli_test posecompass)
    target_compile_definitions(cli_test PRIVATE POSECOMPASS_BINARY="$<TARGET_FILE:posecompass>")
    # The two longest tests of the suite start first at -j (281 s and 108 s).
    pc_test_cost(281 DemoCommandTest.QuickDemoComparesNoneRandomAndPoseCompassAndWritesTheReport)
    pc_test_cost(108 RunCommandTest.RunsTheRegressorStagesWithAGivenSplatAndPredictions)
  endif()
endif()

# The Slurm scripts (scripts/slurm, docs/cluster.md) on a one-node cluster the
# test starts itself; it skips (77) where munge or Slurm cannot run, unless CI=true.
if(POSECOMPASS_BUILD_TESTS)
  add_test(NAME slurm_sharded_score
           COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/slurm/slurm_test.sh $<TARGET_FILE:posecompass>)
  set_tests_properties(slurm_sharded_score PROPERTIES
    LABELS slurm SKIP_RETURN_CODE 77 TIMEOUT 300 COST 20)
endif()
