# Tests are grouped into few executables (link time on two cores); each source mirrors a
# libradar stage. Catch2WithMain: no Catch main compiled here.
file(GLOB RADAR_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/libradar/*.cpp)
add_executable(test_libradar ${RADAR_TEST_SOURCES})
target_link_libraries(test_libradar PRIVATE radar_core Catch2::Catch2WithMain)
target_include_directories(test_libradar PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(test_libradar PRIVATE
  RADAR_SOURCE_DIR="${PROJECT_SOURCE_DIR}" RADAR_BINARY="$<TARGET_FILE:radar>")
add_dependencies(test_libradar radar)
include(Catch)
catch_discover_tests(test_libradar WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})

# The command line end to end: exit codes, error lines, files left behind.
file(GLOB RADAR_CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.sh)
foreach(script ${RADAR_CLI_TESTS})
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME "cli: ${name}" COMMAND bash ${script} $<TARGET_FILE:radar> ${PROJECT_SOURCE_DIR})
endforeach()

# Stability at the extremes (tests/stability): its own executable, run by ctest like the rest.
file(GLOB RADAR_STABILITY_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/stability/*.cpp)
add_executable(test_stability ${RADAR_STABILITY_TESTS})
target_link_libraries(test_stability PRIVATE radar_core Catch2::Catch2WithMain)
target_include_directories(test_stability PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(test_stability PRIVATE RADAR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
catch_discover_tests(test_stability WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})

# Acquisition (tests/daq): protocol, sources, server and clients over loopback.
file(GLOB RADAR_DAQ_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/daq/*.cpp)
add_executable(test_daq ${RADAR_DAQ_TESTS})
target_link_libraries(test_daq PRIVATE radar_daq Catch2::Catch2WithMain)
target_include_directories(test_daq PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(test_daq PRIVATE RADAR_SOURCE_DIR="${PROJECT_SOURCE_DIR}" RADAR_BINARY="$<TARGET_FILE:radar>")
add_dependencies(test_daq radar)
catch_discover_tests(test_daq WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})

# Acquisition end to end (tests/daq/*.sh): front ends, serve and record, as the CLI tests.
file(GLOB RADAR_DAQ_SCRIPTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/daq/*.sh)
foreach(script ${RADAR_DAQ_SCRIPTS})
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME "daq: ${name}" COMMAND bash ${script} $<TARGET_FILE:radar> ${PROJECT_SOURCE_DIR})
endforeach()

# Calibration (tests/calibration): simulated rigs with known truth.
file(GLOB RADAR_CALIBRATION_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/calibration/*.cpp)
add_executable(test_calibration ${RADAR_CALIBRATION_TESTS})
target_link_libraries(test_calibration PRIVATE radar_calibration Catch2::Catch2WithMain)
target_include_directories(test_calibration PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(test_calibration PRIVATE RADAR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
catch_discover_tests(test_calibration WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
