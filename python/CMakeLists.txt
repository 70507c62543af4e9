# The Python module `radar` (docs/python.md), for Debian's /usr/bin/python3: pybind11 over
# radar_core, whose static archive is then compiled position-independent.
pybind11_add_module(radar_python module.cpp process_options.cpp stages.cpp convert.cpp)
set_target_properties(radar_python PROPERTIES OUTPUT_NAME radar RADAR_SHARED_HDF5 ON)
target_link_libraries(radar_python PRIVATE radar_core)
target_include_directories(radar_python PRIVATE ${PROJECT_SOURCE_DIR})
set_target_properties(radar_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
# Installed where Debian's /usr/bin/python3 looks under the prefix (docs/install.md): under
# /usr (the Debian package) lib/python3/dist-packages, elsewhere lib/python3.X/dist-packages,
# which Debian's interpreter searches under /usr/local; any other prefix needs PYTHONPATH.
# Chosen at install time, since `cmake --install --prefix` decides the prefix then.
execute_process(COMMAND ${PYTHON_EXECUTABLE} -c "import sys; print('python%d.%d' % sys.version_info[:2])"
                OUTPUT_VARIABLE RADAR_PYTHON_VERSION_DIR OUTPUT_STRIP_TRAILING_WHITESPACE)
install(CODE "
  if(CMAKE_INSTALL_PREFIX MATCHES \"(^|/)usr/?$\")
    set(radar_python_dest lib/python3/dist-packages)
  else()
    set(radar_python_dest lib/${RADAR_PYTHON_VERSION_DIR}/dist-packages)
  endif()
  file(INSTALL \"$<TARGET_FILE:radar_python>\" DESTINATION \"\${CMAKE_INSTALL_PREFIX}/\${radar_python_dest}\")")
