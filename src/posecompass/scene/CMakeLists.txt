pc_add_module(scene
  SOURCES scene_io.cc scene_checks.cc ply_header.cc ply_reader.cc ply_binary_rows.cc
          ply_ascii_rows.cc ply_writer.cc
          splat_reader.cc spz_reader.cc
  DEPS posecompass_util ZLIB::ZLIB PkgConfig::ZSTD)
pc_add_test(scene_test
  SOURCES scene_test_util.cc ply_reader_test.cc ply_errors_test.cc ply_writer_test.cc
          splat_reader_test.cc spz_reader_test.cc shared_scenes_test.cc
  DEPS posecompass_scene posecompass_util)

