# A third-party device driver, built OUTSIDE csc-teleop's build: a plain C project that needs
# only the plugin ABI header (csc_teleop/device_plugin.h) — no csc-teleop library, no C++.
# tests/unit/test_device_plugins.cpp configures and builds it into a temporary directory:
#   cmake -S tests/plugins/third_party_spring -B TMP -DCSC_TELEOP_INCLUDE_DIR=<csc-teleop>/include
# Besides the driver it builds the same driver as a version-1 table (the loader still loads it)
# and two broken libraries the loader must refuse clearly: one built for another ABI version,
# one that is no driver at all.
cmake_minimum_required(VERSION 3.16)
project(third_party_spring C)

if(NOT CSC_TELEOP_INCLUDE_DIR)
  message(FATAL_ERROR "give -DCSC_TELEOP_INCLUDE_DIR=<dir holding csc_teleop/device_plugin.h>")
endif()
set(CMAKE_C_STANDARD 99)
set(CMAKE_C_VISIBILITY_PRESET hidden)

add_library(csc_device_spring_plant MODULE spring_plant.c)
target_include_directories(csc_device_spring_plant PRIVATE ${CSC_TELEOP_INCLUDE_DIR})
target_link_libraries(csc_device_spring_plant PRIVATE m)
target_compile_options(csc_device_spring_plant PRIVATE -Wall -Wextra -Werror)

add_library(csc_device_spring_plant_abi99 MODULE spring_plant.c)
target_include_directories(csc_device_spring_plant_abi99 PRIVATE ${CSC_TELEOP_INCLUDE_DIR})
target_compile_definitions(csc_device_spring_plant_abi99 PRIVATE SPRING_REPORTED_ABI=99u)
target_link_libraries(csc_device_spring_plant_abi99 PRIVATE m)

add_library(csc_device_spring_plant_abi1 MODULE spring_plant.c)
target_include_directories(csc_device_spring_plant_abi1 PRIVATE ${CSC_TELEOP_INCLUDE_DIR})
target_compile_definitions(csc_device_spring_plant_abi1 PRIVATE SPRING_REPORTED_ABI=1u SPRING_AS_ABI1)
target_link_libraries(csc_device_spring_plant_abi1 PRIVATE m)

add_library(csc_device_not_a_driver MODULE not_a_driver.c)
