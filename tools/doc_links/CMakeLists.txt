# doc_links: every relative link and #anchor in README.md, CHANGELOG.md and
# docs/*.md resolves (check_doc_links.py, run with Debian's interpreter).
# doc_links_fixture_broken runs the checker on a fixture with one broken file
# link and one broken anchor and asserts that both are reported and that it
# exits 1; doc_links_fixture_clean asserts that a fixture of valid links (code
# spans, fences, repeated and punctuated headings) passes.
set(POSECOMPASS_DOC_PYTHON /usr/bin/python3)
if(NOT EXISTS ${POSECOMPASS_DOC_PYTHON})
  message(STATUS "${POSECOMPASS_DOC_PYTHON} not found: no doc_links tests")
  return()
endif()
set(checker ${CMAKE_CURRENT_SOURCE_DIR}/check_doc_links.py)
set(expect ${CMAKE_CURRENT_SOURCE_DIR}/expect_links.cmake)
set(testdata ${CMAKE_CURRENT_SOURCE_DIR}/testdata)

add_test(NAME doc_links COMMAND ${POSECOMPASS_DOC_PYTHON} ${checker} ${PROJECT_SOURCE_DIR})
add_test(NAME doc_links_fixture_broken
         COMMAND ${CMAKE_COMMAND} -DPYTHON=${POSECOMPASS_DOC_PYTHON} -DCHECKER=${checker}
                 -DROOT=${testdata}/broken -DEXPECT_RC=1 -DEXPECT_BROKEN=2
                 "-DEXPECT_LINES=README.md:6: broken link 'docs/missing.md'|docs/guide.md:6: broken anchor '#no-such-heading'"
                 -P ${expect})
add_test(NAME doc_links_fixture_clean
         COMMAND ${CMAKE_COMMAND} -DPYTHON=${POSECOMPASS_DOC_PYTHON} -DCHECKER=${checker}
                 -DROOT=${testdata}/clean -DEXPECT_RC=0 -DEXPECT_BROKEN=0 -P ${expect})
set_tests_properties(doc_links doc_links_fixture_broken doc_links_fixture_clean
                     PROPERTIES LABELS docs)
