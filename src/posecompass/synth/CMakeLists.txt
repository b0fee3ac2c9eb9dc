# Synthetic data with known answers: camera trajectories, scenes of textured
# patches (their splats, exact ray-cast views, the named rooms), the damage a
# reconstruction suffers and what a camera adds, and the pose head's
# pretraining samples (corrupted scene-coordinate maps of random rooms).
pc_add_module(synth
  SOURCES trajectory.cc texture.cc synthetic_scene.cc gaussian_patches.cc ray_cast.cc
          degradations.cc camera_effects.cc rooms.cc coordinate_maps.cc
  DEPS posecompass_geometry posecompass_image posecompass_scene posecompass_util)
pc_add_test(synth_test
  SOURCES trajectory_test.cc synthetic_scene_test.cc ray_cast_test.cc degradations_test.cc
          camera_effects_test.cc coordinate_maps_test.cc
  DEPS posecompass_synth posecompass_render posecompass_util)
