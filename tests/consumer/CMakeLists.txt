# A project of a lab's own, built against the installed toolkit (tests/install/install.sh):
# find_package(radar CONFIG) and its targets are all it needs.
cmake_minimum_required(VERSION 3.18)
project(radar_consumer LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(radar 0.1 CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE radar::core radar::daq radar::calibration)
