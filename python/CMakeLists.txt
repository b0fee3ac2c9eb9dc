# The Python module `posecompass` (pybind11): the extension posecompass._core
# and the pure-Python package around it, importable from the build tree
# (PYTHONPATH=build/python) and installed with `cmake --install`.
#
# Debian's interpreter only: another python3 on PATH (pyenv) cannot see
# Debian's numpy, pybind11 and torch packages.
set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Interpreter the Python module is built for")
find_package(Python3 COMPONENTS Interpreter Development.Module NumPy)
if(Python3_FOUND)
  find_package(pybind11 CONFIG)
endif()
if(NOT Python3_FOUND OR NOT pybind11_FOUND)
  message(STATUS "posecompass Python module: skipped (needs python3-dev, python3-numpy and "
                 "python3-pybind11 for ${Python3_EXECUTABLE})")
  return()
endif()

set(POSECOMPASS_PYTHON_DIR ${CMAKE_BINARY_DIR}/python/posecompass)
# The extension is defined beside its sources (src/), so the layering check
# reads the files it records.
add_subdirectory(src)

# The package's Python files, linked into the build tree beside the extension.
file(GLOB POSECOMPASS_PYTHON_FILES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/posecompass/*.py ${CMAKE_CURRENT_SOURCE_DIR}/posecompass/*.pyi
     ${CMAKE_CURRENT_SOURCE_DIR}/posecompass/py.typed)
file(MAKE_DIRECTORY ${POSECOMPASS_PYTHON_DIR})
foreach(file IN LISTS POSECOMPASS_PYTHON_FILES)
  get_filename_component(name ${file} NAME)
  file(CREATE_LINK ${file} ${POSECOMPASS_PYTHON_DIR}/${name} SYMBOLIC)
endforeach()

# Installed below CMAKE_INSTALL_PREFIX; the default is on Debian's sys.path for
# the prefix /usr/local. Pass an absolute path (e.g. Python3_SITEARCH) to install elsewhere.
set(POSECOMPASS_PYTHON_INSTALL_DIR
    "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages"
    CACHE PATH "Where `cmake --install` puts the posecompass package (relative to the prefix)")
install(TARGETS posecompass_python LIBRARY DESTINATION ${POSECOMPASS_PYTHON_INSTALL_DIR}/posecompass)
install(FILES ${POSECOMPASS_PYTHON_FILES} DESTINATION ${POSECOMPASS_PYTHON_INSTALL_DIR}/posecompass)

if(POSECOMPASS_BUILD_TESTS AND TARGET posecompass)
  # The pytest suite; it compares the module with the CLI on the same inputs.
  add_test(NAME python_tests
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python_tests PROPERTIES
      ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;POSECOMPASS_CLI=$<TARGET_FILE:posecompass>;POSECOMPASS_SHARED_DATA=${POSECOMPASS_SHARED_DATA}"
      TIMEOUT 600
      COST 16)  # seconds on a 2-core machine: CTest -j starts the longest tests first
endif()

if(POSECOMPASS_BUILD_BENCH)
  add_subdirectory(bench)
endif()
