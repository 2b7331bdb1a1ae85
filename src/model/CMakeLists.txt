packrelax_module(model DEPS Eigen3::Eigen)
