# Fast DDS backend of the transport seam (see fastdds_transport.hpp).
# OpenSSL (libcrypto, what Fast DDS's security plugins use): security_diagnosis.cpp says why
# credentials were refused.
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
add_library(csc_transport_fastdds STATIC fastdds_transport.cpp fastdds_qos.cpp security_diagnosis.cpp)
target_link_libraries(csc_transport_fastdds PUBLIC csc_transport csc_msgs_fastdds fastrtps fastcdr
  Threads::Threads PRIVATE OpenSSL::Crypto)
# The generated headers are not ours: include them as system headers so that our warning flags
# do not apply to them.
target_include_directories(csc_transport_fastdds SYSTEM PRIVATE
  $<TARGET_PROPERTY:csc_msgs_fastdds,INTERFACE_INCLUDE_DIRECTORIES>)
target_compile_options(csc_transport_fastdds PRIVATE ${CSC_WARNINGS})
# ThreadSanitizer builds: libfastrtps locks through pthread_mutex_clocklock, which clang 14's
# TSan does not intercept; every executable using this backend gets a definition that TSan sees
# (tests/sanitizers/tsan_clocklock.c says why).
if(CSC_SANITIZER STREQUAL "thread")
  add_library(csc_tsan_clocklock OBJECT ${PROJECT_SOURCE_DIR}/tests/sanitizers/tsan_clocklock.c)
  target_link_libraries(csc_transport_fastdds INTERFACE $<TARGET_OBJECTS:csc_tsan_clocklock>)
  add_dependencies(csc_transport_fastdds csc_tsan_clocklock)
endif()
