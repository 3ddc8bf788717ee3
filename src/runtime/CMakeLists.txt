configure_file(version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/version.hpp @ONLY)

# The loop, node assembly, trial loading, recording: everything a process needs except DDS.
add_library(csc_runtime STATIC periodic_loop.cpp realtime.cpp recorder.cpp shortest_text.cpp recording.cpp node_runtime.cpp trial.cpp
  offline_sim.cpp delay_redesign.cpp trial_summary.cpp steady_state.cpp tuning.cpp tune_files.cpp itae.cpp config_reference.cpp
  child_process.cpp)
target_include_directories(csc_runtime PUBLIC ${CSC_SRC_INCLUDE} $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>)
target_link_libraries(csc_runtime PUBLIC csc_control csc_device csc_transport csc_config nlohmann_json::nlohmann_json
  Threads::Threads)
target_compile_options(csc_runtime PRIVATE ${CSC_WARNINGS})

# Node processes: the real-time loop on a DDS transport.
add_library(csc_node STATIC node_process.cpp network_transport.cpp node_session.cpp node_lifecycle.cpp peer_table.cpp
  node_commands.cpp redesign_coordinator.cpp status_publisher.cpp node_messages.cpp node_summary.cpp)
target_link_libraries(csc_node PUBLIC csc_runtime csc_transport_fastdds csc_transport_cyclonedds spdlog::spdlog fmt::fmt
  CLI11::CLI11)
target_compile_options(csc_node PRIVATE ${CSC_WARNINGS})
