# What both regressor kinds share: the options, the decoded image cache, the
# dataset loader, the toy scene of the tests, the training summaries and the
# libtorch helpers (torch_training.h: batches, the 6-D rotation, the pose loss).
pc_add_module(regressor_common
  SOURCES regressor_options.cc image_cache.cc dataset_images.cc toy_scene.cc training.cc
          torch_training.cc
  DEPS posecompass_io posecompass_image posecompass_geometry posecompass_synth posecompass_util
       TBB::tbb ${TORCH_LIBRARIES})
pc_add_test(regressor_common_test
  SOURCES image_cache_test.cc
  DEPS posecompass_regressor_common posecompass_image posecompass_util)
