# refraction depends on core only; its tests get the virtual river (an independent ray tracer) and the synthetic
# camera networks through rivermetry_testing (tests/CMakeLists.txt).
rivermetry_add_module(NAME rivermetry_refraction DIR refraction
  PUBLIC_DEPS rivermetry_core
  PRIVATE_DEPS Ceres::ceres ${PCL_LIBRARIES})
target_include_directories(rivermetry_refraction PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(rivermetry_refraction PRIVATE ${PCL_DEFINITIONS})
if(RIVERMETRY_SANITIZE OR RIVERMETRY_FUZZ)
  # Eigen disables its "malloc is already aligned" fast path under AddressSanitizer, but the prebuilt (not
  # sanitized) libpcl allocates pcl::PointCloud storage with plain malloc: freeing it here with Eigen's
  # handmade aligned free is a false heap-buffer-overflow. Keep this PCL translation unit on PCL's convention.
  set_source_files_properties(${CMAKE_SOURCE_DIR}/refraction/bed_filter.cc PROPERTIES
    COMPILE_DEFINITIONS EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()
