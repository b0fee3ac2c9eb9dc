# cmake -DPYTHON=... -DCHECKER=... -DROOT=... -DEXPECT_RC=N -DEXPECT_BROKEN=N
#       [-DEXPECT_LINES=a|b] -P expect_links.cmake
# Runs the link checker on ROOT and fails unless it exits with EXPECT_RC,
# reports EXPECT_BROKEN broken links in its summary and prints every line
# that starts with one of EXPECT_LINES ('|'-separated).
execute_process(COMMAND ${PYTHON} ${CHECKER} ${ROOT}
                RESULT_VARIABLE rc
                OUTPUT_VARIABLE out
                ERROR_VARIABLE err)
message(STATUS "check_doc_links ${ROOT} (exit ${rc}):\n${out}${err}")
if(NOT rc STREQUAL "${EXPECT_RC}")
  message(FATAL_ERROR "expected exit status ${EXPECT_RC}, got ${rc}")
endif()
if(NOT out MATCHES "check_doc_links: [0-9]+ files, ${EXPECT_BROKEN} broken links")
  message(FATAL_ERROR "expected a summary of ${EXPECT_BROKEN} broken links")
endif()
if(DEFINED EXPECT_LINES)
  string(REPLACE "|" ";" expected "${EXPECT_LINES}")
  string(REPLACE "\n" ";" printed "${out}")
  foreach(line IN LISTS expected)
    set(found FALSE)
    foreach(candidate IN LISTS printed)
      string(FIND "${candidate}" "${line}" position)
      if(position EQUAL 0)
        set(found TRUE)
      endif()
    endforeach()
    if(NOT found)
      message(FATAL_ERROR "expected a line starting with: ${line}")
    endif()
  endforeach()
endif()
