# The device seam, the registry every device (simulated or, later, a dlopen'ed driver) is
# created through, and the simulated devices (device/sims/<type>.cpp are picked up here and
# registered by registry.cpp).
file(GLOB _sims CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sims/*.cpp)
add_library(csc_device STATIC registry.cpp simulated.cpp sim_devices.cpp udp_bridge.cpp plugin_device.cpp library_trust.cpp
  ${_sims})
# include/: the public C ABI of driver plugins (csc_teleop/device_plugin.h) and its C++ helpers.
target_include_directories(csc_device PUBLIC ${CSC_SRC_INCLUDE} $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(csc_device PUBLIC csc_model csc_config ${CMAKE_DL_LIBS})
target_compile_options(csc_device PRIVATE ${CSC_WARNINGS})

# Driver plugins built in the tree: the simulated Omni and Qube as shared libraries loaded
# through the plugin path (device type `plugin`), into <build>/lib/csc_teleop/devices — the
# directory a node finds next to its executable (../lib/csc_teleop/devices; the libdir of
# GNUInstallDirs in place of lib).
# The same path below the executables' parent in the build tree and in an install prefix.
set(CSC_DEVICE_PLUGIN_RELDIR ${CMAKE_INSTALL_LIBDIR}/csc_teleop/devices CACHE INTERNAL "")
set(CSC_DEVICE_PLUGIN_DIR ${PROJECT_BINARY_DIR}/${CSC_DEVICE_PLUGIN_RELDIR} CACHE INTERNAL "")
target_compile_definitions(csc_device PRIVATE CSC_DEVICE_PLUGIN_RELDIR="${CSC_DEVICE_PLUGIN_RELDIR}")
function(csc_device_plugin name)
  add_library(csc_device_${name} MODULE ${ARGN})
  set_target_properties(csc_device_${name} PROPERTIES
    LIBRARY_OUTPUT_DIRECTORY ${CSC_DEVICE_PLUGIN_DIR}
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  target_link_libraries(csc_device_${name} PRIVATE csc_device)
  # Only the two entry symbols are exported: the static libraries inside stay private, so the
  # plugin's copies never interpose on the host's.
  target_link_options(csc_device_${name} PRIVATE -Wl,--exclude-libs,ALL)
  if(NOT CSC_FUZZ AND NOT CSC_SANITIZER)  # sanitizer runtimes live in the executable: their symbols are undefined here
    target_link_options(csc_device_${name} PRIVATE -Wl,--no-undefined)
  endif()
  target_compile_options(csc_device_${name} PRIVATE ${CSC_WARNINGS})
  install(TARGETS csc_device_${name} LIBRARY DESTINATION ${CSC_DEVICE_PLUGIN_RELDIR})
endfunction()
csc_device_plugin(omni_sim plugins/omni_sim.cpp)
csc_device_plugin(qube_servo2_sim plugins/qube_servo2_sim.cpp)
# Vendor drivers: the vendor library (OpenHaptics' libHD.so, Quanser's libhil.so) is dlopen'ed
# when the device opens, so they build on every machine (tests: tests/fake_vendor/).
csc_device_plugin(geomagic_touch plugins/geomagic_touch.cpp)
csc_device_plugin(quanser_qube_servo2 plugins/quanser_qube_servo2.cpp)
