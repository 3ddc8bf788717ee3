# Transport core: the seam, delay injection, the in-process backend. DDS backends live in
# subfolders, one library each, so a node links only the stacks it uses.
add_library(csc_transport STATIC delay_profile.cpp delay_line.cpp inprocess.cpp text_checks.cpp dds/network_checks.cpp
  dds/dds_transport.cpp)
target_include_directories(csc_transport PUBLIC ${CSC_SRC_INCLUDE})
target_link_libraries(csc_transport PUBLIC csc_config Threads::Threads)
target_compile_options(csc_transport PRIVATE ${CSC_WARNINGS})
add_subdirectory(fastdds)
add_subdirectory(cyclonedds)
