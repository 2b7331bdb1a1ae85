packrelax_module(friction DEPS packrelax_contact PkgConfig::IPOPT)
