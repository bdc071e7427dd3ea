naograsp_module(NAME core PUBLIC_DEPS Eigen3::Eigen yaml-cpp Threads::Threads)
