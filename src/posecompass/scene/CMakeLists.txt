pc_add_module(scene
  SOURCES scene_io.cc scene_checks.cc ply_header.cc ply_reader.cc ply_binary_rows.cc
          ply_ascii_rows.cc ply_writer.cc
          splat_reader.cc spz_reader.cc
  DEPS posecompass_util ZLIB::ZLIB PkgConfig::ZSTD)
pc_add_test(scene_test
  SOURCES scene_test_util.cc ply_reader_test.cc ply_errors_test.cc ply_writer_test.cc
          splat_reader_test.cc spz_reader_test.cc shared_scenes_test.cc
  DEPS posecompass_scene posecompass_util)

# The fuzzer needs clang++ and libFuzzer and takes a minute to build with the
# sanitizers, so it joins CTest only on request:
#   cmake -DPOSECOMPASS_FUZZ_TESTS=ON ...; ctest -L fuzz
option(POSECOMPASS_FUZZ_TESTS "Register a 20-second run of the scene fuzzer with CTest" OFF)
if(POSECOMPASS_FUZZ_TESTS AND POSECOMPASS_BUILD_TESTS)
  find_program(POSECOMPASS_CLANGXX NAMES clang++ clang++-14)
  if(POSECOMPASS_CLANGXX)
    add_test(NAME scene_fuzz
             COMMAND bash ${CMAKE_SOURCE_DIR}/scripts/fuzz_ply.sh 20 ${CMAKE_BINARY_DIR}/fuzz)
    set_tests_properties(scene_fuzz PROPERTIES
                         LABELS fuzz
                         TIMEOUT 900
                         ENVIRONMENT FUZZ_CXX=${POSECOMPASS_CLANGXX})
  else()
    message(STATUS "POSECOMPASS_FUZZ_TESTS: clang++ not found, no fuzz test")
  endif()
endif()
