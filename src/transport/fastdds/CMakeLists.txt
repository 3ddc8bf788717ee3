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
