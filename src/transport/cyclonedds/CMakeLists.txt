# Cyclone DDS backend of the transport seam (see cyclonedds_transport.hpp), with the C types
# idlc generates from the same idl/csc_msgs.idl as the Fast DDS backend's.
find_package(CycloneDDS REQUIRED)
# Final (plain CDR) like fastddsgen 2.3's types; the type names are the IDL scoped names
# ("csc::msg::CompositeSample") on both stacks.
idlc_generate(TARGET csc_msgs_cyclonedds FILES ${PROJECT_SOURCE_DIR}/idl/csc_msgs.idl
  DEFAULT_EXTENSIBILITY final)

add_library(csc_transport_cyclonedds STATIC cyclonedds_transport.cpp cyclonedds_qos.cpp)
# csc_msgs_cyclonedds is an INTERFACE library carrying the generated csc_msgs.c: linked
# PRIVATE, that C file is compiled into this library (with the compiler defaults: our warning
# flags are for our C++ only) and its header stays out of our consumers' include path.
target_link_libraries(csc_transport_cyclonedds PUBLIC csc_transport Threads::Threads
  PRIVATE CycloneDDS::ddsc csc_msgs_cyclonedds)
target_include_directories(csc_transport_cyclonedds SYSTEM PRIVATE
  $<TARGET_PROPERTY:csc_msgs_cyclonedds,INTERFACE_INCLUDE_DIRECTORIES>)
target_compile_options(csc_transport_cyclonedds PRIVATE
  "$<$<COMPILE_LANGUAGE:CXX>:${CSC_WARNINGS}>")
# DDS-Security plugins (authentication, access control, cryptography). Debian's libddsc0debian
# puts them in a private directory that is not on the loader's search path, so the domain
# configuration names them by full path (cyclonedds_qos.cpp); empty when not installed, and a
# secured Cyclone participant is then refused with that reason.
find_path(CSC_CYCLONE_SECURITY_DIR libdds_security_auth.so
  PATHS ${CMAKE_LIBRARY_ARCHITECTURE_DIRS} /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE} /usr/lib /usr/local/lib
  PATH_SUFFIXES libddsc0debian . NO_DEFAULT_PATH)
if(NOT CSC_CYCLONE_SECURITY_DIR)
  set(CSC_CYCLONE_SECURITY_DIR "")
endif()
message(STATUS "Cyclone DDS security plugins: ${CSC_CYCLONE_SECURITY_DIR}")
target_compile_definitions(csc_transport_cyclonedds PRIVATE
  CSC_CYCLONE_SECURITY_DIR="${CSC_CYCLONE_SECURITY_DIR}")
