cmake_minimum_required(VERSION 3.18)
if(POLICY CMP0110)
  cmake_policy(SET CMP0110 NEW)  # test names with spaces and colons
endif()
project(radar VERSION 0.1.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
# Debian's shared HDF5 pulls in libcurl and its ~30 libraries (the S3 driver): linking the
# static archive halves `radar`'s start-up (20 -> 10 ms), a tenth of a fast run.
set(HDF5_USE_STATIC_LIBRARIES ON)
find_package(HDF5 REQUIRED COMPONENTS C)
# Debian's archive is not position-independent: the Python module (a shared object) takes the
# shared library instead (libradar/CMakeLists.txt, RADAR_SHARED_HDF5).
get_filename_component(hdf5_dir ${HDF5_C_LIBRARY_hdf5} DIRECTORY)
find_library(RADAR_HDF5_SHARED NAMES libhdf5.so PATHS ${hdf5_dir} NO_DEFAULT_PATH REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

add_compile_options(-Wall -Wextra)

add_subdirectory(libradar)
add_subdirectory(daq)
add_subdirectory(calibration)
add_subdirectory(apps)
# The Python module (python/), for Debian's interpreter, whichever python3 comes first on PATH.
set(PYTHON_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "the Python the module is built for")
find_package(pybind11 CONFIG REQUIRED)
add_subdirectory(python)

include(CTest)
if(BUILD_TESTING)
  find_package(Catch2 2 REQUIRED)
  add_subdirectory(tests)
endif()
