# refraction depends on core; the virtual river (simulation) is linked for the tests' independent ray tracer.
rivermetry_add_module(NAME rivermetry_refraction DIR refraction
  PUBLIC_DEPS rivermetry_core
  PRIVATE_DEPS rivermetry_simulation Ceres::ceres ${PCL_LIBRARIES})
target_include_directories(rivermetry_refraction PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(rivermetry_refraction PRIVATE ${PCL_DEFINITIONS})
