# Benchmarks (not tests): one executable per bench/<name>.cpp, named bench_<name>.
file(GLOB _benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src ${_benches})
  get_filename_component(name ${src} NAME_WE)
  add_executable(bench_${name} ${src})
  target_compile_definitions(bench_${name} PRIVATE CSC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(bench_${name} PRIVATE benchmark::benchmark csc_config csc_model csc_design csc_control
    csc_transport csc_device csc_runtime csc_transport_fastdds csc_transport_cyclonedds csc_msgs_fastdds)
endforeach()
