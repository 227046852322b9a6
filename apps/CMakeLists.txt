# One binary. Every subcommand lives in its own cmd_*.cc and registers itself (see apps/command.h).
# The command and pipeline code is an OBJECT library so static registration survives linking and the
# apps tests link exactly the same objects as the binary.
file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/apps/*.cc)
list(REMOVE_ITEM _srcs ${CMAKE_SOURCE_DIR}/apps/main.cc)
add_library(rivermetry_apps OBJECT ${_srcs})
set_target_properties(rivermetry_apps PROPERTIES POSITION_INDEPENDENT_CODE ON)  # also linked into the Python module
target_link_libraries(rivermetry_apps PUBLIC
  rivermetry_core rivermetry_simulation rivermetry_sfm rivermetry_refraction
  rivermetry_bathymetry rivermetry_velocimetry rivermetry_discharge CLI11::CLI11)
target_include_directories(rivermetry_apps PUBLIC ${CMAKE_SOURCE_DIR})
add_executable(rivermetry ${CMAKE_SOURCE_DIR}/apps/main.cc)
target_link_libraries(rivermetry PRIVATE rivermetry_apps)
# The installed binary keeps the link path (VTK/PCL need the openmpi library folder, which is not on the loader path).
set_target_properties(rivermetry PROPERTIES INSTALL_RPATH_USE_LINK_PATH TRUE)
install(TARGETS rivermetry RUNTIME DESTINATION bin)
# The shipped Snakefile of `rivermetry batch --engine snakemake` (scripts/station.smk), compiled into the binary so
# that an installed rivermetry finds it without a data folder.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/scripts/station.smk)
file(READ ${CMAKE_SOURCE_DIR}/scripts/station.smk RIVERMETRY_STATION_SMK)
file(CONFIGURE OUTPUT ${CMAKE_BINARY_DIR}/generated/apps/station_smk.h
     CONTENT "// Generated from scripts/station.smk by apps/CMakeLists.txt.\n#pragma once\nnamespace rivermetry {\ninline constexpr const char* kStationSnakefile = R\"SMK(@RIVERMETRY_STATION_SMK@)SMK\";\n}\n"
     @ONLY)
target_include_directories(rivermetry_apps PRIVATE ${CMAKE_BINARY_DIR}/generated)
install(FILES ${CMAKE_SOURCE_DIR}/scripts/station.smk DESTINATION share/rivermetry)
