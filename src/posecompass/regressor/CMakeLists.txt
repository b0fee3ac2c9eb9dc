# The regressors (DESIGN §7), one folder per part, each its own target:
#   common/        posecompass_regressor_common        options, image cache, shared libtorch helpers
#   image/         posecompass_regressor_image         the image regressor (an APR)
#   map_relative/  posecompass_regressor_map_relative  coordinate source, refiner and pose head
#   ./             posecompass_regressor               either kind behind one interface, out-of-fold
# Includes run down only: this folder -> image, map_relative -> common.
add_subdirectory(common)
add_subdirectory(image)
add_subdirectory(map_relative)
pc_add_module(regressor
  SOURCES out_of_fold.cc any_regressor.cc
  DEPS posecompass_regressor_image posecompass_regressor_map_relative posecompass_regressor_common
       posecompass_geometry posecompass_render posecompass_scene posecompass_util)
pc_add_test(regressor_test
  SOURCES out_of_fold_test.cc
  DEPS posecompass_regressor posecompass_regressor_common posecompass_util)
target_compile_definitions(posecompass_regressor PRIVATE POSECOMPASS_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
