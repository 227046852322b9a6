# The velocimetry sources do not use the virtual river; its tests link it
# (tests/CMakeLists.txt).
rivermetry_add_module(NAME rivermetry_velocimetry DIR velocimetry
  PUBLIC_DEPS rivermetry_core
  PRIVATE_DEPS rivermetry_bathymetry Ceres::ceres PkgConfig::LIBAV)
