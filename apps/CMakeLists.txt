# One binary; every subcommand lives in its own cmd_*.cc and registers itself (see apps/command.h).
file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/apps/*.cc)
add_executable(rivermetry ${_srcs})
target_link_libraries(rivermetry PRIVATE
  rivermetry_core rivermetry_simulation rivermetry_sfm rivermetry_refraction
  rivermetry_bathymetry rivermetry_velocimetry rivermetry_discharge CLI11::CLI11)
