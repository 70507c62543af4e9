file(GLOB RADAR_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(radar ${RADAR_APP_SOURCES})
target_link_libraries(radar PRIVATE radar_core radar_daq radar_calibration radar_bench CLI11::CLI11 fmt::fmt)
# Its scripts and data are found beside it, in ../share/radar (apps/resources.h): the build
# tree holds the same layout as an installed prefix (the top level's RADAR_SHARE_FILES).
install(TARGETS radar RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
