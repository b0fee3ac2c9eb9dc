cmake_minimum_required(VERSION 3.22)
project(PoseCompass VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(POSECOMPASS_BUILD_TESTS "Build the unit tests" ON)
option(POSECOMPASS_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(POSECOMPASS_NATIVE "Compile for the host CPU (-march=native)" ON)
option(POSECOMPASS_BUILD_PYTHON "Build the Python module posecompass (pybind11)" ON)
# The Python extension (a shared object) links the module libraries, so every
# static library is compiled as position-independent code.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nanoflann REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(TBB REQUIRED)
find_package(PNG REQUIRED)
find_package(JPEG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
find_package(Torch REQUIRED)  # Debian libtorch-dev ships TorchConfig.cmake
# Only the pnp module links OpenCV (RANSAC-PnP); nothing else may include it.
find_package(OpenCV 4 REQUIRED COMPONENTS core calib3d)
if(POSECOMPASS_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  include(GoogleTest)
endif()
if(POSECOMPASS_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()

include(cmake/PoseCompassModule.cmake)
# The targets, folders, sources and posecompass DEPS that layering_test checks.
set(POSECOMPASS_LAYERING_JSON ${CMAKE_BINARY_DIR}/layering_targets.json)
set(POSECOMPASS_SKIP_MODULES "" CACHE STRING "Modules to leave out of the build (a list)")

# Where the real shared data sits; tests that use it skip when it is absent.
set(POSECOMPASS_SHARED_DATA "${CMAKE_SOURCE_DIR}/../shared/data"
    CACHE PATH "Folder with the real datasets used by tests and benchmarks")

# Modules, bottom to top; a module links only to those listed before it. No
# global include path: each target declares src/ itself and lists the modules
# it includes (cmake/PoseCompassModule.cmake; layering_test checks it).
foreach(module IN ITEMS util geometry pnp io image candidates ranking eval scene render reconstruct
                        synth observability regressor align pipeline experiment)
  if(EXISTS ${CMAKE_SOURCE_DIR}/src/posecompass/${module}/CMakeLists.txt
     AND NOT module IN_LIST POSECOMPASS_SKIP_MODULES)
    add_subdirectory(src/posecompass/${module})
  endif()
endforeach()
add_subdirectory(src/posecompass/cli)
if(POSECOMPASS_BUILD_PYTHON)
  add_subdirectory(python)
endif()
add_subdirectory(fuzz)

if(POSECOMPASS_BUILD_BENCH AND EXISTS ${CMAKE_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
if(POSECOMPASS_BUILD_TESTS)
  add_subdirectory(tools/layering)
  add_subdirectory(tools/doc_links)
  include(cmake/FormatCheck.cmake)
endif()

# Last: every target is recorded by now.
pc_write_layering(${POSECOMPASS_LAYERING_JSON})
