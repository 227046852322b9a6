rivermetry_add_module(NAME rivermetry_bathymetry DIR bathymetry
  PUBLIC_DEPS rivermetry_core
  PRIVATE_DEPS CGAL::CGAL GDAL::GDAL Ceres::ceres)

# The tests measure against the virtual river (simulation/), which the library itself does not use; the
# test target is created later (tests/), so the link is added once the whole project is configured.
function(rivermetry_bathymetry_test_links)
  if(TARGET bathymetry_tests)
    target_link_libraries(bathymetry_tests PRIVATE rivermetry_simulation)
  endif()
endfunction()
cmake_language(DEFER DIRECTORY ${CMAKE_SOURCE_DIR} CALL rivermetry_bathymetry_test_links)
