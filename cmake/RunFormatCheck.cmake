# cmake -DCLANG_FORMAT=... -DROOT=... -P RunFormatCheck.cmake
# Lists the files when the test runs, so a new file is checked without reconfiguring.
file(GLOB_RECURSE files LIST_DIRECTORIES false
     ${ROOT}/src/*.h ${ROOT}/src/*.cc ${ROOT}/bench/*.h ${ROOT}/bench/*.cc
     ${ROOT}/tools/*.h ${ROOT}/tools/*.cc ${ROOT}/fuzz/*.h ${ROOT}/fuzz/*.cc
     ${ROOT}/python/*.h ${ROOT}/python/*.cc)
list(SORT files)
list(LENGTH files count)
execute_process(COMMAND ${CLANG_FORMAT} --dry-run --Werror ${files}
                WORKING_DIRECTORY ${ROOT}
                RESULT_VARIABLE result)
if(NOT result EQUAL 0)
  message(FATAL_ERROR "format_check: files differ from .clang-format (run clang-format -i on them)")
endif()
message(STATUS "format_check: ${count} files formatted")
