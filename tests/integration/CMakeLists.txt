# Integration tests: real processes over DDS on loopback. Serial, with wide time bounds.
add_executable(test_dds_trial test_dds_trial.cpp)
target_link_libraries(test_dds_trial PRIVATE csc_test_deps)
csc_test_pch(test_dds_trial)
add_dependencies(test_dds_trial csc-launch csc-node csc-master csc-slave csc-operator csc-sim csc-design)
gtest_discover_tests(test_dds_trial DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS integration RUN_SERIAL TRUE TIMEOUT 300)

add_executable(test_dds_architectures test_dds_architectures.cpp)
target_link_libraries(test_dds_architectures PRIVATE csc_test_deps)
csc_test_pch(test_dds_architectures)
add_dependencies(test_dds_architectures csc-launch csc-node csc-master csc-slave csc-operator csc-sim)
gtest_discover_tests(test_dds_architectures DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS integration RUN_SERIAL TRUE TIMEOUT 300)

add_executable(test_multihost test_multihost.cpp)
target_link_libraries(test_multihost PRIVATE csc_test_deps)
csc_test_pch(test_multihost)
add_dependencies(test_multihost csc-launch csc-node csc-master csc-slave csc-operator csc-sim)
gtest_discover_tests(test_multihost DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS integration RUN_SERIAL TRUE TIMEOUT 300)

add_executable(test_restart test_restart.cpp)
target_link_libraries(test_restart PRIVATE csc_test_deps)
csc_test_pch(test_restart)
add_dependencies(test_restart csc-master csc-slave csc-operator csc-sim csc-launch csc-estop)
gtest_discover_tests(test_restart DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS integration RUN_SERIAL TRUE TIMEOUT 300)

add_executable(test_udp_bridge test_udp_bridge.cpp)
target_link_libraries(test_udp_bridge PRIVATE csc_test_deps)
csc_test_pch(test_udp_bridge)
add_dependencies(test_udp_bridge csc-master csc-slave csc-operator csc-udp-peer)
gtest_discover_tests(test_udp_bridge DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS integration RUN_SERIAL TRUE TIMEOUT 300)

add_executable(test_dds_security test_dds_security.cpp)
target_link_libraries(test_dds_security PRIVATE csc_test_deps csc_node)
csc_test_pch(test_dds_security)
add_dependencies(test_dds_security csc-launch csc-master csc-slave csc-operator csc-sim)
gtest_discover_tests(test_dds_security DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS integration RUN_SERIAL TRUE TIMEOUT 400)

# The installed package, used from outside the build (find_package, pkg-config, a driver).
add_executable(test_install test_install.cpp)
target_link_libraries(test_install PRIVATE csc_test_deps)
target_compile_definitions(test_install PRIVATE CSC_INSTALL_LIBDIR="${CMAKE_INSTALL_LIBDIR}")
csc_test_pch(test_install)
add_dependencies(test_install csc-sim csc-launch csc-node csc_device_omni_sim csc_device_qube_servo2_sim)
gtest_discover_tests(test_install DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS integration RUN_SERIAL TRUE TIMEOUT 900)

# Trial files whose paths and strings hold shell syntax: nothing runs, every tool works or refuses.
add_executable(test_hostile_paths test_hostile_paths.cpp)
target_link_libraries(test_hostile_paths PRIVATE csc_test_deps)
csc_test_pch(test_hostile_paths)
add_dependencies(test_hostile_paths csc-launch csc-master csc-slave csc-operator csc-sim csc-compare csc-tune)
gtest_discover_tests(test_hostile_paths DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS integration RUN_SERIAL TRUE TIMEOUT 400)

# Hostile text (paths, trial strings, a peer's statuses and commands) through every file the
# tools write and the launcher's terminal output.
add_executable(test_hostile_text test_hostile_text.cpp)
target_link_libraries(test_hostile_text PRIVATE csc_test_deps csc_node)
csc_test_pch(test_hostile_text)
add_dependencies(test_hostile_text csc-launch csc-master csc-slave csc-operator csc-sim csc-compare csc-tune csc-design)
gtest_discover_tests(test_hostile_text DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS integration RUN_SERIAL TRUE TIMEOUT 400)

# What another account on the machine sees: file modes, shared memory, temporary files.
add_executable(test_local_user test_local_user.cpp)
target_link_libraries(test_local_user PRIVATE csc_test_deps)
csc_test_pch(test_local_user)
add_dependencies(test_local_user csc-launch csc-master csc-slave csc-operator csc-sim csc-tune)
gtest_discover_tests(test_local_user DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS integration RUN_SERIAL TRUE TIMEOUT 400)

# Trials across two sites: the WAN test bed (namespaces, NAT, loss, a thin uplink) and a trial
# over it with the WAN profile.
add_executable(test_wan_testbed test_wan_testbed.cpp)
target_link_libraries(test_wan_testbed PRIVATE csc_test_deps)
csc_test_pch(test_wan_testbed)
gtest_discover_tests(test_wan_testbed DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS integration RUN_SERIAL TRUE TIMEOUT 120)
add_executable(test_wan_trial test_wan_trial.cpp)
target_link_libraries(test_wan_trial PRIVATE csc_test_deps)
csc_test_pch(test_wan_trial)
add_dependencies(test_wan_trial csc-launch csc-node csc-master csc-slave csc-operator csc-sim)
gtest_discover_tests(test_wan_trial DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS integration RUN_SERIAL TRUE TIMEOUT 400)

# The live dashboard and report.html in headless Chromium (in a network namespace of its own);
# screenshots and the runs' recordings are kept in test-output/browser.
add_test(NAME browser.dashboard_and_report
  COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/browser/test_dashboard.py --bin $<TARGET_FILE_DIR:csc-launch>
          --config ${PROJECT_SOURCE_DIR}/config --out ${PROJECT_BINARY_DIR}/test-output/browser)
set_tests_properties(browser.dashboard_and_report PROPERTIES LABELS integration RUN_SERIAL TRUE TIMEOUT 600)
# The dashboard on a k x l trial (Ch 11, 2 x 2: six nodes, every one drawn as its recording holds)
# and on a trial across two hosts (two network namespaces joined by a veth pair, one csc-launch
# --host per namespace, the page on host a showing host b's slave). Each well under 2 minutes.
foreach(_b kxl multihost)
  add_test(NAME browser.dashboard_${_b}
    COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/browser/test_dashboard_${_b}.py --bin $<TARGET_FILE_DIR:csc-launch>
            --config ${PROJECT_SOURCE_DIR}/config --out ${PROJECT_BINARY_DIR}/test-output/browser)
  set_tests_properties(browser.dashboard_${_b} PROPERTIES LABELS integration RUN_SERIAL TRUE TIMEOUT 300)
endforeach()
