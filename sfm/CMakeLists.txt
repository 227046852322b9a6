find_package(SQLite3 REQUIRED)
# The sfm sources do not use the virtual river; its tests link it (tests/CMakeLists.txt).
rivermetry_add_module(NAME rivermetry_sfm DIR sfm
  PUBLIC_DEPS rivermetry_core
  PRIVATE_DEPS Ceres::ceres SQLite::SQLite3)
