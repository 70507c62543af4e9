# What `cmake --install build --prefix P` and `cpack -G DEB` deliver (docs/install.md):
# P/bin/radar; P/lib/libradar_*.a with P/include/radar/... and the CMake package
# (find_package(radar CONFIG): radar::core, radar::daq, radar::calibration); the Python module
# in P/lib/python3/dist-packages; and P/share/radar: the figure scripts, the numpy reference,
# the bundled scene and rig, the NI front end. The installed radar finds its share directory
# beside itself (apps/resources.h), so the build tree gets the same layout in build/share/radar.
include(CMakePackageConfigHelpers)

# source file -> its place under share/radar
set(RADAR_SHARE_FILES
    apps/result_figures.py scripts/result_figures.py
    apps/result_report.py scripts/result_report.py
    apps/dem_figures.py scripts/dem_figures.py
    apps/analysis_plots.py scripts/analysis_plots.py
    apps/figure_files.py scripts/figure_files.py
    apps/pareto_plot.py scripts/pareto_plot.py
    calibration/plot_residuals.py scripts/plot_residuals.py
    tests/reference/numpy_pipeline.py scripts/numpy_pipeline.py
    data-samples/drop_h20cm.json data-samples/drop_h20cm.json
    data-samples/drop_h20cm.h5 data-samples/drop_h20cm.h5
    data-samples/rig.json data-samples/rig.json
    data-samples/README.md data-samples/README.md
    daq/frontends/ni_frontend.py frontends/ni_frontend.py
    daq/frontends/radar_frames.py frontends/radar_frames.py
    daq/frontends/ni_example.json frontends/ni_example.json
    daq/frontends/README.md frontends/README.md)
list(LENGTH RADAR_SHARE_FILES n)
math(EXPR last "${n} - 1")
foreach(i RANGE 0 ${last} 2)
  math(EXPR j "${i} + 1")
  list(GET RADAR_SHARE_FILES ${i} from)
  list(GET RADAR_SHARE_FILES ${j} to)
  configure_file(${PROJECT_SOURCE_DIR}/${from} ${PROJECT_BINARY_DIR}/share/radar/${to} COPYONLY)
  get_filename_component(dir ${to} DIRECTORY)
  install(FILES ${PROJECT_SOURCE_DIR}/${from} DESTINATION ${CMAKE_INSTALL_DATADIR}/radar/${dir})
endforeach()

install(EXPORT radarTargets NAMESPACE radar:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/radar)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/radarConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/radarConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/radar)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/radarConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/radarConfig.cmake ${PROJECT_BINARY_DIR}/radarConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/radar)

# cpack -G DEB (in the build directory): one package, its dependencies Debian's runtime
# libraries as dpkg-shlibdeps finds them, plus the interpreter and modules the scripts use.
set(CPACK_PACKAGE_NAME radar)
set(CPACK_PACKAGE_VENDOR "radar tracking toolkit")
set(CPACK_PACKAGE_CONTACT "radar toolkit maintainers <radar@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "CW-radar projectile tracking toolkit: IQ correction, phase, 3-D trajectory, impact speed")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "python3, python3-numpy")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "python3-matplotlib, python3-h5py, python3-scipy")
# For building against the package (find_package(radar)): the libraries' own -dev packages.
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "libceres-dev, libeigen3-dev, libfftw3-dev, libhdf5-dev, libboost-dev, libfmt-dev, nlohmann-json3-dev, libcomedi-dev")
include(CPack)
