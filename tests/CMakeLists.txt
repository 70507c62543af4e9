# Tests are grouped into few executables (link time on two cores), one per module folder;
# each source mirrors a stage. Catch2WithMain: no Catch main compiled here.
include(Catch)

# One Catch executable of the folder's *.cpp, linked against `library`.
function(radar_catch_tests name folder library)
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*.cpp)
  add_executable(${name} ${sources})
  target_link_libraries(${name} PRIVATE ${library} Catch2::Catch2WithMain)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE RADAR_SOURCE_DIR="${PROJECT_SOURCE_DIR}" RADAR_BINARY="$<TARGET_FILE:radar>")
  add_dependencies(${name} radar)
  # A ';' in a test's name splits it into ctest entries that match no test, and Catch exits
  # 0 when nothing ran: --warn NoTests makes that a failure instead of a silent pass.
  catch_discover_tests(${name} WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR} EXTRA_ARGS --warn NoTests)
endfunction()

# The folder's *.sh, each a test "<prefix>: <name>" given the radar binary and the source tree.
function(radar_script_tests prefix folder)
  file(GLOB scripts CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*.sh)
  foreach(script ${scripts})
    get_filename_component(name ${script} NAME_WE)
    add_test(NAME "${prefix}: ${name}" COMMAND bash ${script} $<TARGET_FILE:radar> ${PROJECT_SOURCE_DIR})
  endforeach()
endfunction()

radar_catch_tests(test_libradar libradar radar_core)
# Outputs bit-identical to tests/regression/digests.json (tests/regression/README.md).
add_executable(regression_outputs regression/outputs.cpp)
target_link_libraries(regression_outputs PRIVATE radar_bench)
add_test(NAME "regression: outputs bit-identical" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/regression/regression.sh
         $<TARGET_FILE:radar> ${PROJECT_SOURCE_DIR} $<TARGET_FILE:regression_outputs>)
set_tests_properties("regression: outputs bit-identical" PROPERTIES SKIP_RETURN_CODE 77)
# The command line end to end: exit codes, error lines, files left behind.
radar_script_tests(cli cli)
# Stability at the extremes (tests/stability).
radar_catch_tests(test_stability stability radar_core)
# Acquisition (tests/daq): protocol, sources, server and clients over loopback; and end to
# end (tests/daq/*.sh): front ends, serve and record.
radar_catch_tests(test_daq daq radar_daq)
radar_script_tests(daq daq)
# Calibration (tests/calibration): simulated rigs with known truth.
radar_catch_tests(test_calibration calibration radar_calibration)
# The Python module under Debian's interpreter (tests/python).
if(TARGET radar_python)
add_test(NAME "python: bindings" COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python/test_radar.py)
set_tests_properties("python: bindings" PROPERTIES ENVIRONMENT
  "PYTHONPATH=$<TARGET_FILE_DIR:radar_python>;RADAR_BINARY=$<TARGET_FILE:radar>;RADAR_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endif()
# Recordings of an independent numpy generator through `radar process` (tests/reference).
add_test(NAME "reference: the independent numpy generator" COMMAND /usr/bin/python3
         ${CMAKE_CURRENT_SOURCE_DIR}/reference/test_bench_generator.py $<TARGET_FILE:radar> ${PROJECT_SOURCE_DIR})
# Their coverage: a fixed-seed campaign over the rigs and bench effects (tests/reference/coverage.py).
add_test(NAME "reference: the sigmas cover the errors on the independent generator's bench" COMMAND /usr/bin/python3
         ${CMAKE_CURRENT_SOURCE_DIR}/reference/test_coverage.py $<TARGET_FILE:radar> ${PROJECT_SOURCE_DIR})
set_tests_properties("reference: the sigmas cover the errors on the independent generator's bench" PROPERTIES PROCESSORS 2)
# The dashboard end to end in Debian's headless chromium (tests/browser): its driver,
# playwright-core from npm, is installed into the build tree first.
add_test(NAME "browser: setup" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/browser/setup.sh ${CMAKE_BINARY_DIR}/browser)
set_tests_properties("browser: setup" PROPERTIES FIXTURES_SETUP browser)
add_test(NAME "browser: dashboard" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/browser/dashboard.sh $<TARGET_FILE:radar>
         ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/browser)
set_tests_properties("browser: dashboard" PROPERTIES FIXTURES_REQUIRED browser)
# The installed tree alone, a consumer of the CMake package, the Debian package (tests/install).
add_test(NAME "install: the installed tree works alone, a consumer builds against it, the Debian package"
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/install.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
# The tree's rules (tests/architecture/check_tree.py, docs/architecture.md).
add_test(NAME "architecture: the tree keeps its rules" COMMAND /usr/bin/python3
         ${CMAKE_CURRENT_SOURCE_DIR}/architecture/check_tree.py ${PROJECT_SOURCE_DIR})
