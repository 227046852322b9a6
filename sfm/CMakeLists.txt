find_package(SQLite3 REQUIRED)
rivermetry_add_module(NAME rivermetry_sfm DIR sfm
  PUBLIC_DEPS rivermetry_core
  PRIVATE_DEPS Ceres::ceres SQLite::SQLite3)
