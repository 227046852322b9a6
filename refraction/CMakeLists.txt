rivermetry_add_module(NAME rivermetry_refraction DIR refraction
  PUBLIC_DEPS rivermetry_core
  PRIVATE_DEPS Ceres::ceres ${PCL_LIBRARIES})
target_include_directories(rivermetry_refraction PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(rivermetry_refraction PRIVATE ${PCL_DEFINITIONS})
