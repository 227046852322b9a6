# rivermetry_simulation is linked for the tests on the virtual river (layer order allows it).
rivermetry_add_module(NAME rivermetry_velocimetry DIR velocimetry
  PUBLIC_DEPS rivermetry_core
  PRIVATE_DEPS Ceres::ceres rivermetry_simulation)
