# ThreadSanitizer builds (CSC_SANITIZER=thread): deliberate races and a lock-order inversion
# that scripts/sanitize's TSan runs must report with their suppressions in force.
add_executable(tsan_positive_control tsan_positive_control.cpp)
target_link_libraries(tsan_positive_control PRIVATE csc_transport_fastdds csc_transport_cyclonedds)
target_compile_options(tsan_positive_control PRIVATE ${CSC_WARNINGS})
