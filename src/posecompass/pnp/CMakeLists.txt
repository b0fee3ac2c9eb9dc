pc_add_module(pnp SOURCES pnp.cc DEPS posecompass_geometry posecompass_util
                  Eigen3::Eigen opencv_core opencv_calib3d)
    pc_add_test(pnp_test SOURCES pnp_test.cc DEPS posecompass_pnp posecompass_geometry
                    posecompass_util opencv_core)
