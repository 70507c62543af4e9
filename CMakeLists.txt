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
include(GNUInstallDirs)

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

# docs/fuzzing.md. RADAR_SANITIZE: the whole build and test suite under AddressSanitizer and
# UndefinedBehaviorSanitizer; a UB finding aborts (no recover) so that the test fails.
option(RADAR_SANITIZE "Build everything with -fsanitize=address,undefined" OFF)
# RADAR_FUZZ: only the libraries the libFuzzer targets need (tests/fuzz), instrumented for
# coverage; calibration, apps and the Catch tests are left out to keep that build small.
option(RADAR_FUZZ "Build the libFuzzer targets of tests/fuzz (clang++ only)" OFF)
if(RADAR_SANITIZE AND RADAR_FUZZ)
  message(FATAL_ERROR "RADAR_SANITIZE and RADAR_FUZZ are separate builds: choose one")
endif()
if(RADAR_SANITIZE)
  # EIGEN_MALLOC_ALREADY_ALIGNED: under ASan Eigen stops trusting malloc's 16-byte alignment
  # and offsets its blocks, while Debian's Ceres (not instrumented) frees them as plain malloc
  # blocks: a bad-free whenever one side allocates and the other frees. ASan's malloc is
  # 16-byte aligned on x86-64, as glibc's is, so both sides may take malloc as it is.
  # -fno-sanitize=vptr: Boost.System's error categories, header-only statics compared across
  # libraries, fail UBSan's vptr check without any undefined behaviour (a known false positive).
  add_compile_options(-fsanitize=address,undefined -fno-sanitize=vptr -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -DEIGEN_MALLOC_ALREADY_ALIGNED=1)
  add_link_options(-fsanitize=address,undefined)
endif()
if(RADAR_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "RADAR_FUZZ needs clang++ (libFuzzer): -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

if(RADAR_FUZZ)
  find_package(Threads REQUIRED)
  find_package(ZLIB REQUIRED)
  add_subdirectory(tests/fuzz)  # its own library of the parsers' sources: tests/fuzz/CMakeLists.txt
else()
  add_subdirectory(libradar)
  add_subdirectory(daq)
  add_subdirectory(calibration)
  add_subdirectory(bench)
  add_subdirectory(apps)
  # The Python module (python/), for Debian's interpreter, whichever python3 comes first on
  # PATH; not under the sanitizers (an instrumented module needs an instrumented interpreter).
  if(NOT RADAR_SANITIZE)
    set(PYTHON_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "the Python the module is built for")
    find_package(pybind11 CONFIG REQUIRED)
    add_subdirectory(python)
  endif()
endif()

if(NOT RADAR_FUZZ)
  include(cmake/install.cmake)  # share/radar, the CMake package, the Debian package
endif()

include(CTest)
if(BUILD_TESTING AND NOT RADAR_FUZZ)
  find_package(Catch2 2 REQUIRED)
  add_subdirectory(tests)
endif()
