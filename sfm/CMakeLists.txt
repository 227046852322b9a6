find_package(SQLite3 REQUIRED)
# rivermetry_simulation: only the tests use it (virtual river presets); the sfm sources do not include it.
rivermetry_add_module(NAME rivermetry_sfm DIR sfm
  PUBLIC_DEPS rivermetry_core rivermetry_simulation
  PRIVATE_DEPS Ceres::ceres SQLite::SQLite3)
