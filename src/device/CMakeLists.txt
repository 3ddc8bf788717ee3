# The device seam, the registry every device (simulated or, later, a dlopen'ed driver) is
# created through, and the simulated devices (device/sims/<type>.cpp are picked up here and
# registered by registry.cpp).
file(GLOB _sims CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sims/*.cpp)
add_library(csc_device STATIC registry.cpp simulated.cpp sim_devices.cpp udp_bridge.cpp ${_sims})
target_include_directories(csc_device PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(csc_device PUBLIC csc_model csc_config)
target_compile_options(csc_device PRIVATE ${CSC_WARNINGS})
