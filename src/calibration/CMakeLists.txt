naograsp_module(NAME calibration PUBLIC_DEPS naograsp_core PRIVATE_DEPS Ceres::ceres)
