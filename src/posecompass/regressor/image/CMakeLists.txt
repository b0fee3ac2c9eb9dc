# The image regressor (an absolute pose regressor): a backbone and an MLP head
# from an image to a pose. libtorch is included only by network.cc,
# pose_regressor.cc and the test that writes TorchScript modules; every other
# file sees the plain interface of pose_regressor.h.
pc_add_module(regressor_image
  SOURCES network.cc pose_regressor.cc
  DEPS posecompass_regressor_common posecompass_geometry posecompass_util
       nlohmann_json::nlohmann_json ${TORCH_LIBRARIES})
pc_add_test(regressor_image_test
  SOURCES pose_regressor_test.cc
  DEPS posecompass_regressor_image posecompass_regressor_common posecompass_util)
