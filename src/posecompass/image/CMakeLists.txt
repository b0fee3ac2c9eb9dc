pc_add_module(image
  SOURCES png_io.cc jpeg_io.cc npy_io.cc resize.cc ssim.cc ssim_loss.cc image_maps.cc undistort.cc
  DEPS posecompass_geometry posecompass_util PNG::PNG JPEG::JPEG TBB::tbb)
pc_add_test(image_test
  SOURCES image_io_test.cc jpeg_io_test.cc resize_test.cc ssim_test.cc ssim_loss_test.cc
          image_maps_test.cc undistort_test.cc
  DEPS posecompass_image posecompass_geometry posecompass_util nlohmann_json::nlohmann_json TBB::tbb)
if(TARGET image_test)
  target_compile_definitions(image_test PRIVATE
      POSECOMPASS_IMAGE_TESTDATA="${CMAKE_CURRENT_SOURCE_DIR}/testdata")
endif()
# The training loss against graphdeco's formula in libtorch: a target of its
# own so that image_test and the library do not link libtorch.
pc_add_test(image_torch_test SOURCES ssim_loss_torch_test.cc DEPS posecompass_image ${TORCH_LIBRARIES})
