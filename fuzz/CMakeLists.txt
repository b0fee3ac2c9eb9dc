# The fuzz targets of every reader of a user's file (README "Fuzzing").
#
# - fuzz_seeds_test (this build): writes the seed corpus under
#   <build>/fuzz/seeds with the project's writers; CTest test fuzz_seeds.
# - fuzz/sanitized: the libFuzzer binaries, built with clang++, ASan and UBSan
#   as an ExternalProject into <build>/fuzz/sanitized/bin (target fuzzers).
# - CTest test fuzz: scripts/fuzz.sh runs every target deterministically
#   (-seed=1 -runs=N) on the seeds and fails on any finding.
if(NOT POSECOMPASS_BUILD_TESTS)
  return()
endif()
option(POSECOMPASS_FUZZ "Build the libFuzzer targets with clang++ and run them in CTest" ON)
if(NOT POSECOMPASS_FUZZ)
  return()
endif()

set(fuzz_dir ${CMAKE_BINARY_DIR}/fuzz)

if(TARGET posecompass_pipeline AND TARGET posecompass_synth)
  add_executable(fuzz_seeds_test seeds_test.cc
                 ${CMAKE_SOURCE_DIR}/src/posecompass/scene/scene_test_util.cc
                 ${CMAKE_SOURCE_DIR}/src/posecompass/io/colmap_test_util.cc)
  target_compile_options(fuzz_seeds_test PRIVATE ${POSECOMPASS_WARNINGS})
  target_compile_definitions(fuzz_seeds_test PRIVATE
      POSECOMPASS_SHARED_DATA="${POSECOMPASS_SHARED_DATA}")
  target_link_libraries(fuzz_seeds_test PRIVATE
      posecompass_pipeline posecompass_synth ZLIB::ZLIB PkgConfig::ZSTD
      GTest::gtest GTest::gtest_main)
  add_test(NAME fuzz_seeds COMMAND fuzz_seeds_test)
  set_tests_properties(fuzz_seeds PROPERTIES
      ENVIRONMENT "POSECOMPASS_FUZZ_SEEDS=${fuzz_dir}/seeds"
      FIXTURES_SETUP fuzz_seeds
      LABELS fuzz)
endif()

# clang++ must also link -fsanitize=fuzzer (Debian: libclang-rt-14-dev).
find_program(POSECOMPASS_FUZZ_CXX NAMES clang++ clang++-14 DOC "clang++ for the fuzz targets")
set(fuzz_missing "")
if(NOT POSECOMPASS_FUZZ_CXX)
  set(fuzz_missing "clang++ not found (scripts/setup.sh installs clang and libclang-rt-14-dev)")
else()
  if(NOT POSECOMPASS_FUZZ_PROBED STREQUAL POSECOMPASS_FUZZ_CXX)  # once per compiler
    file(WRITE ${fuzz_dir}/probe/probe.cc
         "#include <cstddef>\n#include <cstdint>\n"
         "extern \"C\" int LLVMFuzzerTestOneInput(const uint8_t*, size_t) { return 0; }\n")
    execute_process(
        COMMAND ${POSECOMPASS_FUZZ_CXX} -fsanitize=fuzzer,address,undefined
                ${fuzz_dir}/probe/probe.cc -o ${fuzz_dir}/probe/probe
        RESULT_VARIABLE probe_result OUTPUT_QUIET ERROR_QUIET)
    set(POSECOMPASS_FUZZ_LINKS ${probe_result} CACHE INTERNAL "")
    set(POSECOMPASS_FUZZ_PROBED ${POSECOMPASS_FUZZ_CXX} CACHE INTERNAL "")
  endif()
  if(NOT POSECOMPASS_FUZZ_LINKS EQUAL 0)
    string(CONCAT fuzz_missing "${POSECOMPASS_FUZZ_CXX} cannot link "
                  "-fsanitize=fuzzer,address,undefined (install libclang-rt-14-dev)")
  endif()
endif()

if(fuzz_missing STREQUAL "")
  include(ExternalProject)
  # The sub-build's own compile jobs: the machines this runs on have few cores.
  set(POSECOMPASS_FUZZ_JOBS 2 CACHE STRING "Parallel compile jobs of the fuzz targets' build")
  ExternalProject_Add(fuzzers
      SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/sanitized
      BINARY_DIR ${fuzz_dir}/sanitized
      CMAKE_GENERATOR ${CMAKE_GENERATOR}
      CMAKE_ARGS -DCMAKE_CXX_COMPILER=${POSECOMPASS_FUZZ_CXX}
                 -DCMAKE_CXX_COMPILER_LAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER}
                 -DPOSECOMPASS_SOURCE_DIR=${CMAKE_SOURCE_DIR}
      BUILD_COMMAND ${CMAKE_COMMAND} --build <BINARY_DIR> -j ${POSECOMPASS_FUZZ_JOBS}
      BUILD_ALWAYS ON
      INSTALL_COMMAND "")
  message(STATUS "Fuzz targets: built with ${POSECOMPASS_FUZZ_CXX}")
  set(fuzz_args --bin ${fuzz_dir}/sanitized/bin)
else()
  message(STATUS "Fuzz targets: not built: ${fuzz_missing}")
  set(fuzz_args --missing "${fuzz_missing}")
endif()

# Under CI=true a missing clang++ fails the test; elsewhere it is skipped (77).
add_test(NAME fuzz
         COMMAND bash ${CMAKE_SOURCE_DIR}/scripts/fuzz.sh --ci ${fuzz_args}
                 --seeds ${fuzz_dir}/seeds --work ${fuzz_dir}/ci)
set_tests_properties(fuzz PROPERTIES
    FIXTURES_REQUIRED fuzz_seeds
    SKIP_RETURN_CODE 77
    TIMEOUT 900
    LABELS fuzz
    COST 68)  # seconds on a 2-core machine: CTest -j starts the longest tests first
