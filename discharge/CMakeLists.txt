rivermetry_add_module(NAME rivermetry_discharge DIR discharge
  PUBLIC_DEPS rivermetry_core)
