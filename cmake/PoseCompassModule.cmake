# pc_add_module(NAME SOURCES a.cc b.cc DEPS other_targets...)
#   Defines the library target posecompass_<NAME>.
# pc_add_test(NAME SOURCES a_test.cc DEPS ...)
#   Defines a GoogleTest executable registered with CTest.
set(POSECOMPASS_WARNINGS -Wall -Wextra -Wpedantic -Wshadow
    -Wno-maybe-uninitialized)

function(pc_add_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(posecompass_${name} STATIC ${ARG_SOURCES})
  target_compile_options(posecompass_${name} PRIVATE ${POSECOMPASS_WARNINGS})
  if(POSECOMPASS_NATIVE)
    target_compile_options(posecompass_${name} PUBLIC -march=native)
  endif()
  target_link_libraries(posecompass_${name} PUBLIC ${ARG_DEPS})
  target_include_directories(posecompass_${name} PUBLIC ${CMAKE_SOURCE_DIR}/src)
endfunction()

function(pc_add_test name)
  if(NOT POSECOMPASS_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_compile_options(${name} PRIVATE ${POSECOMPASS_WARNINGS})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
      POSECOMPASS_SHARED_DATA="${POSECOMPASS_SHARED_DATA}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()
