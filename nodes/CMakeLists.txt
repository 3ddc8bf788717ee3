# Executables. Node processes: csc-master, csc-slave, csc-operator, and csc-node (any nodes,
# several in one process). Tools: csc-sim,
# csc-design, csc-launch, csc-estop (emergency stop of a running trial). They sit side by side: csc-launch starts the nodes from its own
# directory.
foreach(role master slave operator node)
  add_executable(csc-${role} csc_${role}.cpp)
  target_link_libraries(csc-${role} PRIVATE csc_node)
endforeach()

add_executable(csc-sim csc_sim.cpp)
target_link_libraries(csc-sim PRIVATE csc_runtime csc_report CLI11::CLI11)
add_executable(csc-design csc_design.cpp)
target_link_libraries(csc-design PRIVATE csc_runtime CLI11::CLI11 yaml-cpp)
add_executable(csc-launch csc_launch.cpp)
target_link_libraries(csc-launch PRIVATE csc_node csc_dashboard CLI11::CLI11)
add_executable(csc-estop csc_estop.cpp)
target_link_libraries(csc-estop PRIVATE csc_node CLI11::CLI11)
foreach(t csc-sim csc-design csc-launch csc-estop)
  target_compile_options(${t} PRIVATE ${CSC_WARNINGS})
  target_compile_definitions(${t} PRIVATE CSC_PLOT_SCRIPT="${PROJECT_SOURCE_DIR}/scripts/plot")
endforeach()

# Further tools: nodes/tools/csc_<name>.cpp becomes csc-<name> (offline: no DDS).
file(GLOB _tools CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tools/csc_*.cpp)
foreach(src ${_tools})
  get_filename_component(stem ${src} NAME_WE)
  string(REPLACE "csc_" "csc-" exe ${stem})
  string(REPLACE "_" "-" exe ${exe})
  add_executable(${exe} ${src})
  list(APPEND _tool_targets ${exe})
  target_include_directories(${exe} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${exe} PRIVATE csc_runtime csc_report CLI11::CLI11 yaml-cpp)
  target_compile_options(${exe} PRIVATE ${CSC_WARNINGS})
  target_compile_definitions(${exe} PRIVATE CSC_PLOT_SCRIPT="${PROJECT_SOURCE_DIR}/scripts/plot"
                                           CSC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()

# Installed side by side in bin/ (csc-launch starts the nodes from its own directory); the
# nodes find driver plugins in ../lib/csc_teleop/devices.
install(TARGETS csc-master csc-slave csc-operator csc-node csc-sim csc-design csc-launch csc-estop ${_tool_targets}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
