file(GLOB RADAR_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(radar ${RADAR_APP_SOURCES})
target_link_libraries(radar PRIVATE radar_core radar_daq radar_calibration CLI11::CLI11 fmt::fmt)
# The bench finds its plotting script in the source tree (or --plot-script).
target_compile_definitions(radar PRIVATE RADAR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
