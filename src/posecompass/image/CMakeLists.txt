pc_add_module(image
  SOURCES png_io.cc npy_io.cc resize.cc ssim.cc image_maps.cc
  DEPS posecompass_util PNG::PNG)
pc_add_test(image_test
  SOURCES image_io_test.cc resize_test.cc ssim_test.cc image_maps_test.cc
  DEPS posecompass_image posecompass_util nlohmann_json::nlohmann_json)
if(TARGET image_test)
  target_compile_definitions(image_test PRIVATE
      POSECOMPASS_IMAGE_TESTDATA="${CMAKE_CURRENT_SOURCE_DIR}/testdata")
endif()
