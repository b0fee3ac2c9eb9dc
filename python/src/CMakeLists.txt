# posecompass._core, the extension (see ../CMakeLists.txt).
set(POSECOMPASS_PYTHON_DEPS
    posecompass_candidates posecompass_eval posecompass_geometry posecompass_image posecompass_io
    posecompass_observability posecompass_ranking posecompass_render posecompass_scene
    posecompass_util)
set(POSECOMPASS_PYTHON_SOURCES
    module.cc bindings.h conversions.h bind_io.cc bind_ranking.cc bind_render.cc conversions.cc)
# NO_EXTRAS: no LTO or stripping; the libraries are plain static ones.
pybind11_add_module(posecompass_python MODULE NO_EXTRAS ${POSECOMPASS_PYTHON_SOURCES})
target_compile_options(posecompass_python PRIVATE ${POSECOMPASS_WARNINGS})
target_include_directories(posecompass_python PRIVATE ${PROJECT_SOURCE_DIR}/src
                                                      ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(posecompass_python PRIVATE ${POSECOMPASS_PYTHON_DEPS} TBB::tbb)
set_target_properties(posecompass_python PROPERTIES
    OUTPUT_NAME _core
    LIBRARY_OUTPUT_DIRECTORY ${POSECOMPASS_PYTHON_DIR})
pc_record_layering(posecompass_python program
    SOURCES ${POSECOMPASS_PYTHON_SOURCES} DEPS ${POSECOMPASS_PYTHON_DEPS})

