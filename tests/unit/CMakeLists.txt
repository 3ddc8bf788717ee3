# One executable per tests/unit/test_*.cpp; each is discovered test by test.
# Files named test_dds_* or test_rt_* touch DDS or real-time timing: they run serially.
file(GLOB _unit_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
# In-process loads find the in-tree driver plugins here (a test executable does not sit where a
# node does, next to ../lib/csc_teleop/devices); spawned nodes find them next to themselves.
set(_unit_env "CSC_DEVICE_PLUGIN_PATH=${CSC_DEVICE_PLUGIN_DIR}")
foreach(src ${_unit_tests})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE csc_test_deps)
  csc_test_pch(${name})
  if(name MATCHES "^test_(dds|rt)_")
    # One label each: gtest_discover_tests mangles list-valued properties.
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS serial RUN_SERIAL TRUE TIMEOUT 120 ENVIRONMENT "${_unit_env}")
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit TIMEOUT 120 ENVIRONMENT "${_unit_env}")
  endif()
endforeach()
# The plugin tests load the in-tree driver plugins and spawn nodes.
add_dependencies(test_rt_device_plugins csc_device_omni_sim csc_device_qube_servo2_sim csc_device_geomagic_touch
  csc_device_quanser_qube_servo2 csc_fake_hd csc_fake_hil csc-sim csc-slave csc-master csc-operator)
# The loop's zero-allocation test runs over every DDS backend by name (make_network_transport).
target_link_libraries(test_rt_loop_no_alloc PRIVATE csc_node)
# The node process's parts (lifecycle, peer table, commands, coordinator, status) live in csc_node.
target_link_libraries(test_node_lifecycle PRIVATE csc_node)
