# The Python module `radar` (docs/python.md), for Debian's /usr/bin/python3: pybind11 over
# radar_core, whose static archive is then compiled position-independent.
pybind11_add_module(radar_python module.cpp process_options.cpp stages.cpp convert.cpp)
set_target_properties(radar_python PROPERTIES OUTPUT_NAME radar RADAR_SHARED_HDF5 ON)
target_link_libraries(radar_python PRIVATE radar_core)
target_include_directories(radar_python PRIVATE ${PROJECT_SOURCE_DIR})
set_target_properties(radar_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
