# The libFuzzer targets, a project of its own: configured with clang++ by
# fuzz/CMakeLists.txt (an ExternalProject of the main build), built with
# AddressSanitizer and UndefinedBehaviorSanitizer, from the sources of the
# modules that read users' files only. Nothing here finds or links libtorch.
cmake_minimum_required(VERSION 3.22)
project(PoseCompassFuzz LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

set(POSECOMPASS_SOURCE_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../.." CACHE PATH "The PoseCompass tree")
get_filename_component(src "${POSECOMPASS_SOURCE_DIR}/src" ABSOLUTE)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nanoflann REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(TBB REQUIRED)
find_package(ZLIB REQUIRED)
find_package(PNG REQUIRED)
find_package(JPEG REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)

# No NDEBUG: the project's and Eigen's assertions stay on. Line tables are
# enough for symbolised reports and compile faster than full debug info.
set(sanitize -fsanitize=address,undefined -fno-sanitize-recover=undefined)
add_compile_options(-O1 -gline-tables-only -fno-omit-frame-pointer ${sanitize})
add_link_options(${sanitize})

# Every library source of these modules (tests and test helpers left out),
# and the run config from the pipeline module (image: io reads frame images).
set(modules util geometry image io candidates ranking scene)
# The run config with its field table, and the option structs it is made of
# that have no module of their own here (regressor_options.cc needs no libtorch).
set(sources "${src}/posecompass/pipeline/config_value.cc"
            "${src}/posecompass/pipeline/run_config.cc"
            "${src}/posecompass/pipeline/run_config_fields.cc"
            "${src}/posecompass/regressor/common/regressor_options.cc"
            "${src}/posecompass/align/align_method.cc"
            "${src}/posecompass/reconstruct/init_mode.cc"
            "${src}/posecompass/observability/observability_variant.cc")
foreach(module IN LISTS modules)
  file(GLOB module_sources CONFIGURE_DEPENDS "${src}/posecompass/${module}/*.cc")
  list(FILTER module_sources EXCLUDE REGEX "_test(_util)?\\.cc$")
  list(APPEND sources ${module_sources})
endforeach()
add_library(posecompass_readers STATIC ${sources})
# Compiled as a unity build (the sources in batches, so the headers they share
# are parsed once a batch): about two thirds of the CPU time of one unit a
# source. File-local names must be unique within it, as in the main build.
set_target_properties(posecompass_readers PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)
target_compile_options(posecompass_readers PRIVATE -fsanitize=fuzzer-no-link)
target_include_directories(posecompass_readers PUBLIC "${src}" "${POSECOMPASS_SOURCE_DIR}")
target_link_libraries(posecompass_readers PUBLIC
    Eigen3::Eigen nanoflann::nanoflann fmt::fmt spdlog::spdlog nlohmann_json::nlohmann_json
    TBB::tbb ZLIB::ZLIB PNG::PNG JPEG::JPEG PkgConfig::ZSTD)

# One binary per fuzz/<format>_fuzzer.cc.
file(GLOB targets CONFIGURE_DEPENDS "${POSECOMPASS_SOURCE_DIR}/fuzz/*_fuzzer.cc")
foreach(target_source IN LISTS targets)
  get_filename_component(target "${target_source}" NAME_WE)
  add_executable(${target} "${target_source}")
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${target} PRIVATE posecompass_readers)
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")
endforeach()
