file(GLOB RADAR_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(radar ${RADAR_APP_SOURCES})
target_link_libraries(radar PRIVATE radar_core CLI11::CLI11 fmt::fmt)
