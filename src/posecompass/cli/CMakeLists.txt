# Every command lives in its own *_command.cc and registers itself; they are
# compiled once into an object library shared by the binary and the CLI tests.
file(GLOB POSECOMPASS_COMMAND_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/*_command.cc)
set(POSECOMPASS_SKIP_COMMANDS "" CACHE STRING "Command sources (e.g. render_command.cc) to leave out")
foreach(skipped IN LISTS POSECOMPASS_SKIP_COMMANDS)
  list(FILTER POSECOMPASS_COMMAND_SOURCES EXCLUDE REGEX "/${skipped}$")
endforeach()
add_library(posecompass_cli OBJECT command_registry.cc cli_common.cc ${POSECOMPASS_COMMAND_SOURCES})
target_compile_options(posecompass_cli PRIVATE ${POSECOMPASS_WARNINGS})
set(POSECOMPASS_CLI_DEPS CLI11::CLI11 spdlog::spdlog)
foreach(module IN ITEMS util geometry io image candidates ranking eval scene render synth
                        observability regressor align pipeline experiment)
  if(TARGET posecompass_${module})
    list(APPEND POSECOMPASS_CLI_DEPS posecompass_${module})
  endif()
endforeach()
target_link_libraries(posecompass_cli PUBLIC ${POSECOMPASS_CLI_DEPS})

add_executable(posecompass main.cc)
target_link_libraries(posecompass PRIVATE posecompass_cli)
set_target_properties(posecompass PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

file(GLOB POSECOMPASS_CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
foreach(skipped IN LISTS POSECOMPASS_SKIP_COMMANDS)
  string(REPLACE ".cc" "_test.cc" skipped_test ${skipped})
  list(FILTER POSECOMPASS_CLI_TESTS EXCLUDE REGEX "/${skipped_test}$")
endforeach()
if(POSECOMPASS_CLI_TESTS)
  pc_add_test(cli_test SOURCES ${POSECOMPASS_CLI_TESTS} DEPS posecompass_cli)
endif()
