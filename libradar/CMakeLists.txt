configure_file(base/version.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/libradar/base/version.h @ONLY)
# The commit the build is made from, rewritten at every build when it changed (cmake/commit.cmake).
set(RADAR_COMMIT_SOURCE ${CMAKE_CURRENT_BINARY_DIR}/generated/commit.cpp)
execute_process(COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUT=${RADAR_COMMIT_SOURCE}
                -P ${PROJECT_SOURCE_DIR}/cmake/commit.cmake)
add_custom_target(radar_commit BYPRODUCTS ${RADAR_COMMIT_SOURCE}
                  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUT=${RADAR_COMMIT_SOURCE}
                          -P ${PROJECT_SOURCE_DIR}/cmake/commit.cmake)

# Each stage is one header + one source. Sources that include ceres/ceres.h are kept few
# (the IQ, joint-vertical and batch fits, locate_ceres.cpp, the saturating campaign law in
# power_law_ceres.cpp; fit_common.h and batch_track_model.h are included by those alone)
# because its headers dominate build time.
file(GLOB RADAR_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cpp)
add_library(radar_core STATIC ${RADAR_CORE_SOURCES} ${RADAR_COMMIT_SOURCE})
add_dependencies(radar_core radar_commit)
set_target_properties(radar_core PROPERTIES EXPORT_NAME core)
target_include_directories(radar_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/radar>)
target_include_directories(radar_core SYSTEM PUBLIC ${HDF5_INCLUDE_DIRS})
target_link_libraries(radar_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json fmt::fmt
                                 PRIVATE Ceres::ceres PkgConfig::FFTW3)
# The static HDF5 for the executables (half the start-up of the shared one's), the shared one
# for a consumer with the property RADAR_SHARED_HDF5 (the Python module).
target_link_libraries(radar_core PUBLIC
  "$<IF:$<BOOL:$<TARGET_PROPERTY:RADAR_SHARED_HDF5>>,${RADAR_HDF5_SHARED},${HDF5_C_LIBRARIES}>")
target_compile_definitions(radar_core PUBLIC ${HDF5_C_DEFINITIONS})
install(TARGETS radar_core EXPORT radarTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/ ${CMAKE_CURRENT_BINARY_DIR}/generated/libradar/
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/radar/libradar FILES_MATCHING PATTERN "*.h")
