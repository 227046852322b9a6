rivermetry_add_module(NAME rivermetry_simulation DIR simulation
  PUBLIC_DEPS rivermetry_core)
