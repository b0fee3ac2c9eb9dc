# pc_add_module(NAME [OBJECT] SOURCES a.cc b.cc DEPS posecompass_x ... other_targets...)
#   Defines the library target posecompass_<NAME> (static, or an object library
#   with OBJECT) for the folder src/posecompass/<NAME>/; a module in a nested
#   folder is named by its path with '_' for '/' (src/posecompass/regressor/common/
#   is posecompass_regressor_common).
# pc_add_test(NAME SOURCES a_test.cc DEPS ...)
#   Defines a GoogleTest executable registered with CTest.
# pc_add_program(NAME SOURCES main.cc DEPS ...)
#   Defines an executable (a tool that tests run, a benchmark).
#
# The DEPS convention: a target lists exactly the posecompass modules that its
# own files #include (direct edges only; a test lists its own module too), plus
# the third-party targets it uses. Every target declares src/ as its own
# include directory; there is no global one. Each call records the target's
# folder, sources and posecompass DEPS, and pc_write_layering() writes them to
# a JSON file that layering_test (tools/layering) compares with the includes.
set(POSECOMPASS_WARNINGS -Wall -Wextra -Wpedantic -Wshadow
    -Wno-maybe-uninitialized)

# Appends {"name", "kind", "module", "folder", "sources", "deps"} for `target`
# to the global property POSECOMPASS_LAYERING_TARGETS. `kind` is library, test
# or program; paths are relative to the project's source folder.
function(pc_record_layering target kind)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  file(RELATIVE_PATH folder ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
  set(module "")
  if(folder MATCHES "^src/posecompass/([a-z_]+(/[a-z_]+)*)$")
    string(REPLACE "/" "_" module ${CMAKE_MATCH_1})
  endif()
  set(sources "")
  foreach(source IN LISTS ARG_SOURCES)
    get_filename_component(absolute ${source} ABSOLUTE BASE_DIR ${CMAKE_CURRENT_SOURCE_DIR})
    file(RELATIVE_PATH relative ${PROJECT_SOURCE_DIR} ${absolute})
    list(APPEND sources "\"${relative}\"")
  endforeach()
  set(deps "")
  foreach(dep IN LISTS ARG_DEPS)
    if(dep MATCHES "^posecompass_([a-z_]+)$")
      list(APPEND deps "\"${CMAKE_MATCH_1}\"")
    endif()
  endforeach()
  list(JOIN sources ", " sources)
  list(JOIN deps ", " deps)
  set_property(GLOBAL APPEND PROPERTY POSECOMPASS_LAYERING_TARGETS
    "{\"name\": \"${target}\", \"kind\": \"${kind}\", \"module\": \"${module}\", \"folder\": \"${folder}\", \"sources\": [${sources}], \"deps\": [${deps}]}")
endfunction()

# Writes the recorded targets to `path` ({"targets": [...]}); the file is
# rewritten only when its contents change.
function(pc_write_layering path)
  get_property(targets GLOBAL PROPERTY POSECOMPASS_LAYERING_TARGETS)
  list(JOIN targets ",\n  " targets)
  file(CONFIGURE OUTPUT ${path} CONTENT "{\"targets\": [\n  ${targets}\n]}\n" @ONLY)
endfunction()

# Unity builds: a target's sources are compiled in batches of
# POSECOMPASS_UNITY_BATCH files, so the headers they share (Eigen, fmt,
# nlohmann::json, GoogleTest, libtorch) are parsed once a batch instead of once
# a file; on a 2-core machine this about halves the compile time of a fresh
# build (docs/benchmarks.md). File-local names (anonymous namespaces, statics)
# must therefore be unique within a target: a clash is a compile error in the
# batch that joins them. -DPOSECOMPASS_UNITY_BUILD=OFF compiles file by file.
option(POSECOMPASS_UNITY_BUILD "Compile each target's sources in batches (unity build)" ON)
set(POSECOMPASS_UNITY_BATCH 8 CACHE STRING "Sources per unity batch")
function(pc_unity target)
  if(POSECOMPASS_UNITY_BUILD)
    set_target_properties(${target} PROPERTIES UNITY_BUILD ON
                          UNITY_BUILD_BATCH_SIZE ${POSECOMPASS_UNITY_BATCH})
  endif()
endfunction()

function(pc_add_module name)
  cmake_parse_arguments(ARG "OBJECT" "" "SOURCES;DEPS" ${ARGN})
  file(RELATIVE_PATH folder ${PROJECT_SOURCE_DIR}/src/posecompass ${CMAKE_CURRENT_SOURCE_DIR})
  string(REPLACE "/" "_" folder_module "${folder}")
  if(NOT folder_module STREQUAL name)
    message(FATAL_ERROR "pc_add_module(${name}) in src/posecompass/${folder}: name it ${folder_module}")
  endif()
  if(ARG_OBJECT)
    add_library(posecompass_${name} OBJECT ${ARG_SOURCES})
  else()
    add_library(posecompass_${name} STATIC ${ARG_SOURCES})
  endif()
  target_compile_options(posecompass_${name} PRIVATE ${POSECOMPASS_WARNINGS})
  if(POSECOMPASS_NATIVE)
    target_compile_options(posecompass_${name} PUBLIC -march=native)
  endif()
  target_link_libraries(posecompass_${name} PUBLIC ${ARG_DEPS})
  target_include_directories(posecompass_${name} PUBLIC ${PROJECT_SOURCE_DIR}/src)
  pc_record_layering(posecompass_${name} library SOURCES ${ARG_SOURCES} DEPS ${ARG_DEPS})
  pc_unity(posecompass_${name})
endfunction()

function(pc_add_test name)
  if(NOT POSECOMPASS_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_compile_options(${name} PRIVATE ${POSECOMPASS_WARNINGS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
      POSECOMPASS_SHARED_DATA="${POSECOMPASS_SHARED_DATA}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
  pc_record_layering(${name} test SOURCES ${ARG_SOURCES} DEPS ${ARG_DEPS})
  pc_unity(${name})
endfunction()

function(pc_add_program name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_compile_options(${name} PRIVATE ${POSECOMPASS_WARNINGS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  pc_record_layering(${name} program SOURCES ${ARG_SOURCES} DEPS ${ARG_DEPS})
  pc_unity(${name})
endfunction()

# pc_test_cost(SECONDS TEST...): CTest -j starts the tests with the highest
# COST first; without it (a fresh build has no Testing/Temporary/CTestCostData.txt)
# the longest tests can start last and leave one core idle at the end. SECONDS
# is a test's measured time on a 2-core machine (docs/benchmarks.md). The
# tests may be discovered ones (gtest_discover_tests adds them when CTest
# reads the folder), so their properties are set from a file that CTest reads
# after the discovered tests, not at configure time.
function(pc_test_cost seconds)
  set(file ${CMAKE_CURRENT_BINARY_DIR}/test_costs.cmake)
  get_property(listed DIRECTORY PROPERTY POSECOMPASS_TEST_COSTS)
  if(NOT listed)
    file(WRITE ${file} "# Written by pc_test_cost (cmake/PoseCompassModule.cmake).\n")
    set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${file})
  endif()
  foreach(test IN LISTS ARGN)
    file(APPEND ${file} "set_tests_properties([=[${test}]=] PROPERTIES COST ${seconds})\n")
    set_property(DIRECTORY APPEND PROPERTY POSECOMPASS_TEST_COSTS ${test})
  endforeach()
endfunction()
