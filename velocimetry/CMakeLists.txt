rivermetry_add_module(NAME rivermetry_velocimetry DIR velocimetry
  PUBLIC_DEPS rivermetry_core
  PRIVATE_DEPS Ceres::ceres)
