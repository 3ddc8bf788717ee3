# libFuzzer targets (CSC_FUZZ=ON, clang only; bench/fuzz builds and runs them). Every library
# of the build is compiled with ASan + UBSan (top-level CMakeLists.txt); the libraries that take
# input apart (CSC_FUZZ_COVERED below) and the targets also get libFuzzer's coverage
# instrumentation; the targets link libFuzzer's main. Seed corpora: tests/fuzz/corpus/<target>/.
function(csc_fuzz_target name)
  add_executable(${name} ${name}.cpp)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(${name} PRIVATE ${CSC_WARNINGS})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer-no-link)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${name} PRIVATE ${ARGN})
endfunction()

# A node's receive path without the design libraries (the sample targets run NodeRuntime only:
# the same sources csc_runtime compiles, so that they build and run without the whole tree).
add_library(csc_fuzz_node STATIC ${PROJECT_SOURCE_DIR}/src/runtime/node_runtime.cpp
  ${PROJECT_SOURCE_DIR}/src/runtime/recorder.cpp ${PROJECT_SOURCE_DIR}/src/runtime/shortest_text.cpp)
target_include_directories(csc_fuzz_node PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(csc_fuzz_node PUBLIC csc_transport csc_config Threads::Threads)

# The trial-file loader and --set overrides.
csc_fuzz_target(fuzz_trial_loader csc_runtime)

# Text from the network (transport/text_checks), the DDS core's cut of outgoing text to the wire's
# bounds, the network settings' address checks.
csc_fuzz_target(fuzz_text_checks csc_transport)

# A received stream sample, Fast DDS: generated type support, backend decode, NodeRuntime.
csc_fuzz_target(fuzz_sample_fastdds csc_fuzz_node csc_msgs_fastdds fastrtps fastcdr)
target_include_directories(fuzz_sample_fastdds SYSTEM PRIVATE
  $<TARGET_PROPERTY:csc_msgs_fastdds,INTERFACE_INCLUDE_DIRECTORIES>)

find_package(CycloneDDS REQUIRED)  # its imported targets are scoped to the directory that finds it
# A received stream sample, Cyclone DDS: libddsc's normalize and read, backend decode,
# NodeRuntime. csc_msgs_cyclonedds (INTERFACE) compiles idlc's csc_msgs.c into the target.
csc_fuzz_target(fuzz_sample_cyclonedds csc_fuzz_node CycloneDDS::ddsc csc_msgs_cyclonedds)
target_include_directories(fuzz_sample_cyclonedds SYSTEM PRIVATE
  $<TARGET_PROPERTY:csc_msgs_cyclonedds,INTERFACE_INCLUDE_DIRECTORIES>)
# idlc's custom command lives in src/transport/cyclonedds: the backend's build runs it first.
add_dependencies(fuzz_sample_cyclonedds csc_transport_cyclonedds)

# Coverage guides the fuzzers through the code that parses a trial file, checks text and
# decodes a sample (the trial's keys are read in config, runtime, control and device; samples
# in transport and the node's acceptance). csc_design and csc_model (root search, LMIs, pole
# placement) run on what was parsed: instrumenting them slowed every loader run and every unit
# test of this build (the same build runs the unit tests under ASan) and added nothing to find.
set(CSC_FUZZ_COVERED csc_config csc_runtime csc_control csc_device csc_transport csc_transport_fastdds
  csc_transport_cyclonedds csc_fuzz_node)
foreach(t IN LISTS CSC_FUZZ_COVERED)
  target_compile_options(${t} PRIVATE -fsanitize=fuzzer-no-link)
endforeach()
