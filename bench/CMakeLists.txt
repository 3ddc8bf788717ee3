# Benchmarks (not tests): one executable per bench/<name>.cpp, named bench_<name>.
# raw_dds.hpp drives both vendors' raw APIs: the Cyclone C types (idlc) beside the Fast DDS C++
# ones (both generated headers are called csc_msgs.h: the C one is included by directory).
find_package(CycloneDDS REQUIRED)
file(GLOB _benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src ${_benches})
  get_filename_component(name ${src} NAME_WE)
  add_executable(bench_${name} ${src})
  target_compile_definitions(bench_${name} PRIVATE CSC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    CSC_BINARY_DIR="${PROJECT_BINARY_DIR}")
  target_include_directories(bench_${name} PRIVATE ${PROJECT_BINARY_DIR}/src/transport)
  target_link_libraries(bench_${name} PRIVATE benchmark::benchmark csc_config csc_model csc_design csc_control
    csc_transport csc_device csc_runtime csc_transport_fastdds csc_transport_cyclonedds csc_msgs_fastdds
    csc_node CycloneDDS::ddsc csc_msgs_cyclonedds)
endforeach()
add_dependencies(bench_node_cpu csc-launch csc-master csc-slave csc-operator)
