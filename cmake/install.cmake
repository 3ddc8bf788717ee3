# Installing csc-teleop: the libraries of the offline stack (config, model, design, control,
# transport core, devices, runtime) as the exported package csc_teleop (find_package and
# pkg-config), their headers, the nodes and tools, the in-tree driver plugins, the example
# configs. The DDS backends are used through the installed nodes; their libraries stay
# internal (their generated message types are not a stable interface).
#
#   cmake --install build --prefix /opt/csc      then, in another project:
#   find_package(csc_teleop REQUIRED)  target_link_libraries(app PRIVATE csc_teleop::csc_runtime)
#   or: pkg-config --cflags --libs csc_teleop    (a driver: pkg-config --cflags csc_teleop_device_plugin)
include(CMakePackageConfigHelpers)

set(CSC_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/csc_teleop)
set(CSC_INSTALL_PLUGINDIR ${CSC_DEVICE_PLUGIN_RELDIR})

set(CSC_EXPORTED_LIBRARIES csc_runtime csc_control csc_design csc_device csc_transport csc_model csc_config)
install(TARGETS ${CSC_EXPORTED_LIBRARIES} EXPORT csc_teleopTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(EXPORT csc_teleopTargets NAMESPACE csc_teleop:: DESTINATION ${CSC_INSTALL_CMAKEDIR})

# Headers keep their src/ layout under include/csc_teleop/; the DDS backends' and the node
# process's headers are left out with their libraries.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/src/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/csc_teleop
  FILES_MATCHING PATTERN "*.hpp" PATTERN "*.h"
  PATTERN "fastdds" EXCLUDE PATTERN "cyclonedds" EXCLUDE
  PATTERN "network_transport.hpp" EXCLUDE PATTERN "node_process.hpp" EXCLUDE)
install(FILES ${PROJECT_BINARY_DIR}/src/runtime/generated/version.hpp
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/csc_teleop/runtime)
# The plugin ABI (C) and its C++ helpers.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/csc_teleop DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/ DESTINATION ${CMAKE_INSTALL_DATADIR}/csc_teleop/config)

configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/csc_teleopConfig.cmake.in
  ${PROJECT_BINARY_DIR}/cmake/csc_teleopConfig.cmake
  INSTALL_DESTINATION ${CSC_INSTALL_CMAKEDIR}
  PATH_VARS CSC_INSTALL_PLUGINDIR CMAKE_INSTALL_INCLUDEDIR CMAKE_INSTALL_DATADIR)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/cmake/csc_teleopConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/cmake/csc_teleopConfig.cmake ${PROJECT_BINARY_DIR}/cmake/csc_teleopConfigVersion.cmake
  DESTINATION ${CSC_INSTALL_CMAKEDIR})

# pkg-config: static libraries, so every library they need is listed (in link order).
set(CSC_PC_LIBS "")
foreach(lib ${CSC_EXPORTED_LIBRARIES})
  string(APPEND CSC_PC_LIBS " -l${lib}")
endforeach()
string(APPEND CSC_PC_LIBS " ${DSDP_LIBRARY} -l${CMAKE_DL_LIBS} -pthread")
# Relocatable: the prefix is found from the .pc file's own place (an install with --prefix or
# DESTDIR elsewhere than CMAKE_INSTALL_PREFIX still works).
file(RELATIVE_PATH CSC_PC_RELPREFIX "/p/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/p")
configure_file(${CMAKE_CURRENT_LIST_DIR}/csc_teleop.pc.in ${PROJECT_BINARY_DIR}/cmake/csc_teleop.pc @ONLY)
configure_file(${CMAKE_CURRENT_LIST_DIR}/csc_teleop_device_plugin.pc.in
  ${PROJECT_BINARY_DIR}/cmake/csc_teleop_device_plugin.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/cmake/csc_teleop.pc ${PROJECT_BINARY_DIR}/cmake/csc_teleop_device_plugin.pc
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
