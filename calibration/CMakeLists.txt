# Geometry and IQ-hardware calibration (Ceres), on top of libradar. bundle.cpp is the one
# translation unit here that includes ceres/ceres.h.
file(GLOB RADAR_CALIBRATION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(radar_calibration STATIC ${RADAR_CALIBRATION_SOURCES})
target_link_libraries(radar_calibration PUBLIC radar_core fmt::fmt nlohmann_json::nlohmann_json PRIVATE Ceres::ceres)
set_target_properties(radar_calibration PROPERTIES EXPORT_NAME calibration)
install(TARGETS radar_calibration EXPORT radarTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(FILES calibrate.h observability.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/radar/calibration)
