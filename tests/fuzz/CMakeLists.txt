# libFuzzer targets (docs/fuzzing.md), built only with -DRADAR_FUZZ=ON and clang++. The
# libraries are compiled with -fsanitize=fuzzer-no-link (the top level) for coverage; each
# target adds libFuzzer's main.
function(radar_fuzz_target name library)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE ${library})
  target_include_directories(fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
endfunction()

radar_fuzz_target(protocol radar_daq)
radar_fuzz_target(scene_json radar_core)
radar_fuzz_target(geometry_json radar_core)
radar_fuzz_target(import_setup radar_core)
radar_fuzz_target(import_csv radar_core)
radar_fuzz_target(recording radar_core)
