# rivermetry_add_module(NAME <lib> DIR <folder> PUBLIC_DEPS ... PRIVATE_DEPS ...)
# One static library per folder. Sources are the folder's *.cc files; public headers are its *.h files.
# Heavy libraries (PCL, CGAL, GDAL) go into PRIVATE_DEPS so they never reach an includer.
function(rivermetry_add_module)
  cmake_parse_arguments(M "" "NAME;DIR" "PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/${M_DIR}/*.cc)
  file(GLOB _hdrs CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/${M_DIR}/*.h)
  if(NOT _srcs)  # a module whose sources are still to come: keep the target so dependants link
    set(_empty ${CMAKE_BINARY_DIR}/empty_${M_NAME}.cc)
    file(WRITE ${_empty} "// empty\n")
    set(_srcs ${_empty})
  endif()
  add_library(${M_NAME} STATIC ${_srcs} ${_hdrs})
  # Position-independent: a Python module (a shared object) links these static libraries too.
  set_target_properties(${M_NAME} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_include_directories(${M_NAME} PUBLIC ${CMAKE_SOURCE_DIR})
  target_link_libraries(${M_NAME} PUBLIC ${M_PUBLIC_DEPS} PRIVATE ${M_PRIVATE_DEPS})
  set_property(GLOBAL APPEND PROPERTY RIVERMETRY_PUBLIC_HEADERS ${_hdrs})
  set_property(GLOBAL APPEND PROPERTY RIVERMETRY_MODULES ${M_NAME})
endfunction()

# rivermetry_add_test(<module>): one GoogleTest binary per folder tests/<module>/, registered in CTest.
function(rivermetry_add_test MODULE)
  file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/${MODULE}/*.cc)
  add_executable(${MODULE}_tests ${_srcs} ${CMAKE_SOURCE_DIR}/tests/test_main.cc)
  target_link_libraries(${MODULE}_tests PRIVATE rivermetry_${MODULE} GTest::gtest ${ARGN})
  target_compile_definitions(${MODULE}_tests PRIVATE
    RIVERMETRY_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    RIVERMETRY_BINARY_DIR="${CMAKE_BINARY_DIR}")
  # One CTest entry per binary (not per test case): the suites' fixtures generate a virtual river or run
  # COLMAP once in SetUpTestSuite, which per-case processes would repeat (and, under ctest -j, race on).
  add_test(NAME ${MODULE}_tests COMMAND ${MODULE}_tests WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties(${MODULE}_tests PROPERTIES LABELS ${MODULE} TIMEOUT 1800)
endfunction()
