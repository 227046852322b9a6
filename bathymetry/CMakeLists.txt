# The bathymetry sources do not use the virtual river; its tests link it
# (tests/CMakeLists.txt).
rivermetry_add_module(NAME rivermetry_bathymetry DIR bathymetry
  PUBLIC_DEPS rivermetry_core
  PRIVATE_DEPS CGAL::CGAL GDAL::GDAL Ceres::ceres)
