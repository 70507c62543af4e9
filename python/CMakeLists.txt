# The Python module `radar` (docs/python.md), for Debian's /usr/bin/python3: pybind11 over
# radar_core, whose static archive is then compiled position-independent.
pybind11_add_module(radar_python module.cpp process_options.cpp stages.cpp convert.cpp)
set_target_properties(radar_python PROPERTIES OUTPUT_NAME radar RADAR_SHARED_HDF5 ON)
target_link_libraries(radar_python PRIVATE radar_core)
target_include_directories(radar_python PRIVATE ${PROJECT_SOURCE_DIR})
set_target_properties(radar_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
# Where Debian's /usr/bin/python3 looks under a prefix of /usr (docs/install.md): another
# prefix P needs PYTHONPATH=P/lib/python3/dist-packages.
install(TARGETS radar_python LIBRARY DESTINATION lib/python3/dist-packages)
