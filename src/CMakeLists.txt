# One library per stage of the data flow; each folder owns its CMakeLists.txt.
add_subdirectory(config)
add_subdirectory(model)
add_subdirectory(design)
add_subdirectory(control)
add_subdirectory(transport)
add_subdirectory(device)
add_subdirectory(runtime)
add_subdirectory(dashboard)
