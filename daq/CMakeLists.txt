# Acquisition: sources, the stream protocol, server and clients (Boost.Asio, threads).
# libradar never includes daq.
find_package(Threads REQUIRED)
file(GLOB RADAR_DAQ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(radar_daq STATIC ${RADAR_DAQ_SOURCES})
target_link_libraries(radar_daq PUBLIC radar_core Boost::headers Threads::Threads fmt::fmt)
