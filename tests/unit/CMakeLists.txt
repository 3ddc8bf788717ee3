# One executable per tests/unit/test_*.cpp; each is discovered test by test.
# Files named test_dds_* or test_rt_* touch DDS or real-time timing: they run serially.
file(GLOB _unit_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
# Sanitizer builds leave out test_rt_loop_no_alloc: it defines malloc, calloc, realloc, operator
# new and the pthread mutex calls itself (its counters) and forwards them to glibc, which takes
# the place of the sanitizer runtime's own interceptors of the same functions — TSan would lose
# every mutex (false races everywhere), ASan would free glibc's blocks with its allocator. The
# normal build runs it; scripts/sanitize says so when it runs.
if(CSC_SANITIZER)
  list(FILTER _unit_tests EXCLUDE REGEX "/test_rt_loop_no_alloc\\.cpp$")
  message(STATUS "CSC_SANITIZER=${CSC_SANITIZER}: test_rt_loop_no_alloc not built (its malloc and mutex "
    "interposers replace the sanitizer's; the normal build runs it)")
endif()
# In-process loads find the in-tree driver plugins here (a test executable does not sit where a
# node does, next to ../lib/csc_teleop/devices); spawned nodes find them next to themselves.
set(_unit_env "CSC_DEVICE_PLUGIN_PATH=${CSC_DEVICE_PLUGIN_DIR}")
# Instrumented code runs 2-20 times slower (tests/support/time_scale.hpp scales the tests' own
# wall-clock bounds by the same factor); ctest's per-test limit follows.
set(_unit_timeout 120)
if(CSC_SANITIZER)
  set(_unit_timeout 900)
endif()
foreach(src ${_unit_tests})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE csc_test_deps)
  csc_test_pch(${name})
  if(name MATCHES "^test_(dds|rt)_")
    # One label each: gtest_discover_tests mangles list-valued properties.
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS serial RUN_SERIAL TRUE TIMEOUT ${_unit_timeout} ENVIRONMENT "${_unit_env}")
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit TIMEOUT ${_unit_timeout} ENVIRONMENT "${_unit_env}")
  endif()
endforeach()
# The plugin tests load the in-tree driver plugins and spawn nodes.
add_dependencies(test_rt_device_plugins csc_device_omni_sim csc_device_qube_servo2_sim csc_device_geomagic_touch
  csc_device_quanser_qube_servo2 csc_fake_hd csc_fake_hil csc-sim csc-slave csc-master csc-operator)
# The loop's zero-allocation test runs over every DDS backend by name (make_network_transport).
if(TARGET test_rt_loop_no_alloc)
  target_link_libraries(test_rt_loop_no_alloc PRIVATE csc_node)
endif()
# The node process's parts (lifecycle, peer table, commands, coordinator, status) live in csc_node.
target_link_libraries(test_node_lifecycle PRIVATE csc_node)
# The dashboard and report.html (a real HTTP client against the server).
target_link_libraries(test_dashboard PRIVATE csc_dashboard PkgConfig::CPPHTTPLIB)
