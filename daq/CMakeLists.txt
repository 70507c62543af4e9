# Acquisition: sources, the stream protocol, server and clients (Boost.Asio, threads).
# libradar never includes daq.
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)  # the frames' CRC-32
file(GLOB RADAR_DAQ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(radar_daq STATIC ${RADAR_DAQ_SOURCES})
target_link_libraries(radar_daq PUBLIC radar_core Boost::headers Threads::Threads fmt::fmt PRIVATE ZLIB::ZLIB)

# Comedi cards (comedi_device.cpp) when comedilib is installed (Debian: libcomedi-dev);
# without it open_comedi() reports "built without Comedi". PUBLIC: the tests know which.
pkg_check_modules(COMEDI IMPORTED_TARGET comedilib)
if(COMEDI_FOUND)
  target_link_libraries(radar_daq PRIVATE PkgConfig::COMEDI)
else()
  find_library(COMEDI_LIBRARY comedi)
  find_path(COMEDI_INCLUDE_DIR comedilib.h)
  if(COMEDI_LIBRARY AND COMEDI_INCLUDE_DIR)
    set(COMEDI_FOUND TRUE)
    target_link_libraries(radar_daq PRIVATE ${COMEDI_LIBRARY})
    target_include_directories(radar_daq PRIVATE ${COMEDI_INCLUDE_DIR})
  endif()
endif()
if(COMEDI_FOUND)
  target_compile_definitions(radar_daq PUBLIC RADAR_HAVE_COMEDI)
  message(STATUS "Comedi: found, the --comedi backend is built")
else()
  message(STATUS "Comedi: not found (libcomedi-dev), --comedi reports \"built without Comedi\"")
endif()

# The dashboard's page, compiled in (one file: no web build step).
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/index.html)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/index.html RADAR_DASHBOARD_PAGE)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/dashboard_page.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/dashboard_page.cpp @ONLY)
target_sources(radar_daq PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/dashboard_page.cpp)

set_target_properties(radar_daq PROPERTIES EXPORT_NAME daq)
install(TARGETS radar_daq EXPORT radarTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/radar/daq
        FILES_MATCHING PATTERN "*.h" PATTERN "frontends" EXCLUDE PATTERN "dashboard" EXCLUDE)
