# The Python module `rivermetry` (pybind11): the stages and data types of the C++ libraries with numpy arrays
# in and out (docs/python.md). Built into <build>/python/rivermetry/ — importable with
# PYTHONPATH=<build>/python — and installed by `cmake --install` into the interpreter's dist-packages.
set(_pkg ${CMAKE_BINARY_DIR}/python/rivermetry)
file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
# NO_EXTRAS: no LTO (linking the static libraries with -flto would take minutes), no strip.
pybind11_add_module(rivermetry_python MODULE NO_EXTRAS ${_srcs})
set_target_properties(rivermetry_python PROPERTIES OUTPUT_NAME _rivermetry LIBRARY_OUTPUT_DIRECTORY ${_pkg})
target_link_libraries(rivermetry_python PRIVATE rivermetry_apps)
target_include_directories(rivermetry_python PRIVATE ${CMAKE_SOURCE_DIR} ${Python_NumPy_INCLUDE_DIRS})

# The pure-Python part of the package next to the extension, and the type stubs generated from the built
# module (python/generate_stubs.py: signatures and docstrings as the module reports them).
file(GLOB _py CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/rivermetry/*.py)
set(_py_out)
foreach(f ${_py})
  get_filename_component(n ${f} NAME)
  add_custom_command(OUTPUT ${_pkg}/${n} COMMAND ${CMAKE_COMMAND} -E copy_if_different ${f} ${_pkg}/${n}
                     DEPENDS ${f} COMMENT "python package: ${n}")
  list(APPEND _py_out ${_pkg}/${n})
endforeach()
add_custom_command(OUTPUT ${_pkg}/_rivermetry.pyi ${_pkg}/py.typed
                   COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${CMAKE_BINARY_DIR}/python
                           ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/generate_stubs.py ${_pkg}
                   DEPENDS rivermetry_python ${_py_out} ${CMAKE_CURRENT_SOURCE_DIR}/generate_stubs.py
                   COMMENT "python package: type stubs")
add_custom_target(rivermetry_python_package ALL DEPENDS ${_py_out} ${_pkg}/_rivermetry.pyi)

if(NOT RIVERMETRY_PYTHON_INSTALL_DIR)
  set(RIVERMETRY_PYTHON_INSTALL_DIR
      lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages)
endif()
install(DIRECTORY ${_pkg} DESTINATION ${RIVERMETRY_PYTHON_INSTALL_DIR}
        FILES_MATCHING PATTERN "*.py" PATTERN "*.pyi" PATTERN "py.typed" PATTERN "*.so")
