# layering_test: the includes between modules are the DEPS that CMake declares
# (STYLE 17). The checker is a library so that its fixture tests run the same code.
add_library(layering_check STATIC layering_check.cc)
target_compile_options(layering_check PRIVATE ${POSECOMPASS_WARNINGS})
target_include_directories(layering_check PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(layering_check PUBLIC posecompass_util nlohmann_json::nlohmann_json)
pc_record_layering(layering_check library SOURCES layering_check.cc DEPS posecompass_util)

pc_add_test(layering_test SOURCES layering_check_test.cc DEPS layering_check posecompass_util)
target_compile_definitions(layering_test PRIVATE
    POSECOMPASS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    POSECOMPASS_LAYERING_JSON="${POSECOMPASS_LAYERING_JSON}"
    POSECOMPASS_LAYERING_TESTDATA="${CMAKE_CURRENT_SOURCE_DIR}/testdata")
