# format_check: every .h/.cc under src/, bench/, tools/, fuzz/ and python/ is formatted as
# .clang-format says (clang-format --dry-run --Werror). Registered only when
# clang-format is installed (scripts/setup.sh installs it).
find_program(POSECOMPASS_CLANG_FORMAT NAMES clang-format clang-format-14)
if(POSECOMPASS_CLANG_FORMAT)
  add_test(NAME format_check
           COMMAND ${CMAKE_COMMAND} -DCLANG_FORMAT=${POSECOMPASS_CLANG_FORMAT}
                   -DROOT=${PROJECT_SOURCE_DIR} -P ${PROJECT_SOURCE_DIR}/cmake/RunFormatCheck.cmake)
  set_tests_properties(format_check PROPERTIES LABELS format)
else()
  message(STATUS "clang-format not found: no format_check test")
endif()
