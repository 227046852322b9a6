# Benchmarks: programs that print their figures (never timed unit tests). One per module, bench/<name>.cc.
file(GLOB _b CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/bench/*.cc)
foreach(src ${_b})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE rivermetry_core rivermetry_simulation rivermetry_sfm rivermetry_refraction
    rivermetry_bathymetry rivermetry_velocimetry rivermetry_discharge rivermetry_testing)
endforeach()
