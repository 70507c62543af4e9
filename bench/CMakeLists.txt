# `radar bench`'s measurements (docs/benchmarks.md): the estimator ladder, the acquisition
# path, the calibration; above libradar, daq and calibration, which know nothing of it.
file(GLOB RADAR_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(radar_bench STATIC ${RADAR_BENCH_SOURCES})
target_link_libraries(radar_bench PUBLIC radar_core radar_daq radar_calibration fmt::fmt nlohmann_json::nlohmann_json)
