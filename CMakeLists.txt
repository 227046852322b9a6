cmake_minimum_required(VERSION 3.20)
# C is enabled because PCL's VTK dependency needs MPI::MPI_C (see ARCHITECTURE.md, build facts).
project(rivermetry VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(RIVERMETRY_BUILD_TESTS "Build the GoogleTest suites" ON)
option(RIVERMETRY_SANITIZE "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(RIVERMETRY_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
# The Python module (python/, docs/python.md): on when Debian's python3-dev, pybind11-dev and python3-numpy are
# there; off in sanitizer and fuzz builds (an ASan runtime cannot be loaded into a plain interpreter).
if(RIVERMETRY_SANITIZE OR RIVERMETRY_FUZZ)
  option(RIVERMETRY_PYTHON "Build the Python module rivermetry (pybind11)" OFF)
else()
  option(RIVERMETRY_PYTHON "Build the Python module rivermetry (pybind11)" ON)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

if(RIVERMETRY_SANITIZE OR RIVERMETRY_FUZZ)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

list(APPEND CMAKE_MODULE_PATH /usr/share/cmake/geographiclib ${CMAKE_CURRENT_SOURCE_DIR}/cmake)

find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(GeographicLib REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio calib3d features2d video)
find_package(Ceres REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(MPI COMPONENTS C)   # must precede PCL (VTK's config refers to MPI::MPI_C)
find_package(PCL 1.12 REQUIRED COMPONENTS common io kdtree search filters surface)
find_package(CGAL REQUIRED)
find_package(GDAL REQUIRED)
find_package(PkgConfig REQUIRED)
# FFmpeg's demuxer library: the container metadata of a video (its creation time; velocimetry/video_metadata.h).
pkg_check_modules(LIBAV REQUIRED IMPORTED_TARGET libavformat libavutil)
if(RIVERMETRY_PYTHON)
  # The system interpreter, whose dist-packages hold Debian's numpy and pytest (not a pyenv or venv one first
  # on PATH), unless one is named with -DPython_EXECUTABLE.
  if(NOT Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python 3.9 COMPONENTS Interpreter Development.Module NumPy)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.10 CONFIG QUIET)
  if(NOT Python_FOUND OR NOT Python_NumPy_FOUND OR NOT pybind11_FOUND)
    message(STATUS "rivermetry: Python module off (needs python3-dev, python3-numpy and pybind11-dev: "
                   "scripts/install_deps.sh installs them)")
    set(RIVERMETRY_PYTHON OFF)
  endif()
endif()

add_compile_options(-Wall -Wextra -Wno-unused-parameter)

include(cmake/rivermetry_module.cmake)

add_subdirectory(core)
add_subdirectory(simulation)
add_subdirectory(sfm)
add_subdirectory(refraction)
add_subdirectory(bathymetry)
add_subdirectory(velocimetry)
add_subdirectory(discharge)
add_subdirectory(testing)   # test support (truth-making helpers) for tests/ and bench/, not a layer
add_subdirectory(apps)
if(RIVERMETRY_PYTHON)
  add_subdirectory(python)
endif()

if(RIVERMETRY_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
add_subdirectory(bench)
if(RIVERMETRY_FUZZ)
  add_subdirectory(fuzz)
endif()
