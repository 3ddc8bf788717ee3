# One library per stage of the data flow; each folder owns its CMakeLists.txt. seam/ is header-only:
# the plain values (device state, stream sample) device/, transport/ and control/ all exchange.
add_subdirectory(config)
add_subdirectory(model)
add_subdirectory(design)
add_subdirectory(control)
add_subdirectory(transport)
add_subdirectory(device)
add_subdirectory(runtime)
add_subdirectory(dashboard)
