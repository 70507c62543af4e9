# libFuzzer targets (docs/fuzzing.md), built only with -DRADAR_FUZZ=ON and clang++.
#
# The parsers under test and every source their symbols reach, compiled here with the fuzz
# flags of the top level (-fsanitize=fuzzer-no-link,...: coverage for the fuzzer) into one
# library. Not the whole of radar_core: its Ceres stages, which none of these reach, would
# treble the build. A parser that comes to call another stage fails to link here, naming the
# symbol: add that stage's source to the list.
set(RADAR_FUZZ_SOURCES
    libradar/base/atomic_file.cpp libradar/base/errors.cpp libradar/base/option_fields.cpp libradar/files/geometry_file.cpp libradar/recording/hdf5_io.cpp
    libradar/files/importer.cpp libradar/files/importer_text.cpp libradar/recording/non_finite.cpp libradar/recording/recording.cpp
    libradar/recording/recording_layout.cpp libradar/recording/setup.cpp
    libradar/base/scene.cpp libradar/files/scene_json.cpp libradar/sim/simulator.cpp libradar/sim/bench_synth.cpp libradar/sim/bench_effects.cpp libradar/base/text_lines.cpp
    libradar/dem/dump_reader.cpp libradar/files/trajectory_csv.cpp libradar/files/campaign_table.cpp
    daq/protocol.cpp daq/stream.cpp daq/auth.cpp daq/dashboard_command.cpp)
list(TRANSFORM RADAR_FUZZ_SOURCES PREPEND ${PROJECT_SOURCE_DIR}/)
configure_file(${PROJECT_SOURCE_DIR}/libradar/base/version.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/libradar/base/version.h @ONLY)
set(commit_source ${CMAKE_CURRENT_BINARY_DIR}/generated/commit.cpp)
execute_process(COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUT=${commit_source}
                -P ${PROJECT_SOURCE_DIR}/cmake/commit.cmake)
add_library(radar_fuzz_parsers STATIC ${RADAR_FUZZ_SOURCES} ${commit_source})
target_include_directories(radar_fuzz_parsers PUBLIC ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_include_directories(radar_fuzz_parsers SYSTEM PUBLIC ${HDF5_INCLUDE_DIRS})
target_compile_definitions(radar_fuzz_parsers PUBLIC ${HDF5_C_DEFINITIONS})
target_link_libraries(radar_fuzz_parsers PUBLIC Eigen3::Eigen ${HDF5_C_LIBRARIES} nlohmann_json::nlohmann_json
                                                fmt::fmt Boost::headers Threads::Threads ZLIB::ZLIB)

# Each target adds libFuzzer's main.
foreach(name protocol scene_json geometry_json import_setup import_csv recording dem_dump websocket trajectory_csv campaign_table)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE radar_fuzz_parsers)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
endforeach()
