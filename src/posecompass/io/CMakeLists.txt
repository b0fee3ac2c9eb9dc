pc_add_module(io
  SOURCES dataset.cc pose_table.cc seven_scenes.cc cambridge.cc colmap.cc nerf.cc
          pose_csv_dataset.cc seven_scenes_writer.cc dataset_export.cc render_folder.cc
          frame_image.cc colmap_binary.cc colmap_points.cc scene_units.cc
  DEPS posecompass_geometry posecompass_image posecompass_util nlohmann_json::nlohmann_json
       spdlog::spdlog)
pc_add_test(io_test
  SOURCES dataset_test.cc pose_table_test.cc seven_scenes_writer_test.cc dataset_export_test.cc
          render_folder_test.cc camera_distortion_test.cc colmap_binary_test.cc capture_test.cc
          colmap_test_util.cc scene_units_test.cc
  DEPS posecompass_io posecompass_geometry posecompass_image posecompass_util)
