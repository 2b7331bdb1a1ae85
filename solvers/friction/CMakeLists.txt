packrelax_module(friction DEPS packrelax_contact packrelax_newton PkgConfig::IPOPT)
