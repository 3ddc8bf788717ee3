cmake_minimum_required(VERSION 3.22)
# C is needed by Cyclone DDS's generated code (later) and DSDP.
project(csc_teleop VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(CSC_BUILD_TESTS "Build the unit and integration tests" ON)
option(CSC_BUILD_BENCH "Build the benchmarks" ON)
# libFuzzer targets (fuzz/): a separate clang build (bench/fuzz configures build-fuzz/). Every
# library is then compiled with ASan + UBSan and libFuzzer's coverage instrumentation, so this
# is never part of the normal g++ build.
option(CSC_FUZZ "Build the libFuzzer targets in fuzz/ (clang only; see bench/fuzz)" OFF)
if(CSC_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "CSC_FUZZ=ON needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++ "
      "-DCMAKE_C_COMPILER=clang (got ${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER}); bench/fuzz does this. "
      "Install clang with: apt-get install clang libclang-rt-dev")
  endif()
  # UBSan reports abort (a finding), they do not just print. libFuzzer's coverage
  # instrumentation goes only on the code that takes input apart (fuzz/CMakeLists.txt:
  # CSC_FUZZ_COVERED): the numeric solvers of csc_design and csc_model, where the loader spends
  # its time solving the designs it loaded, stay without it, and so do the tests.
  set(CSC_SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_compile_options(${CSC_SANITIZE})
  add_link_options(${CSC_SANITIZE})
endif()

# Sanitizer builds (scripts/sanitize configures build-tsan/ and build-asan/): clang, every
# target of the tree instrumented — the libraries, the node executables the integration tests
# spawn, the driver plugins, the tests. The vendor libraries (Fast DDS, Cyclone DDS, yaml-cpp,
# spdlog, ...) come from Debian uninstrumented; tests/sanitizers/*.supp say what that implies.
#   thread   ThreadSanitizer
#   address  AddressSanitizer + UndefinedBehaviorSanitizer (a UBSan finding aborts)
set(CSC_SANITIZER "" CACHE STRING "Instrument every target: thread (TSan) or address (ASan + UBSan); clang only")
set_property(CACHE CSC_SANITIZER PROPERTY STRINGS "" thread address)
# CSC_SANITIZER=address with CSC_FUZZ=ON is one build for both (the same ASan + UBSan flags; the
# coverage instrumentation only on the parsing and receiving libraries): scripts/sanitize's
# build-asan/ runs the unit tests and the fuzz targets from the same instrumented libraries.
if(CSC_SANITIZER)
  if(CSC_FUZZ AND NOT CSC_SANITIZER STREQUAL "address")
    message(FATAL_ERROR "CSC_FUZZ=ON means ASan + UBSan: it combines with CSC_SANITIZER=address only")
  endif()
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "CSC_SANITIZER=${CSC_SANITIZER} is set up for clang (configure with -DCMAKE_CXX_COMPILER=clang++ "
      "-DCMAKE_C_COMPILER=clang; scripts/sanitize does this), got ${CMAKE_CXX_COMPILER_ID}")
  endif()
  if(CSC_SANITIZER STREQUAL "thread")
    set(CSC_SANITIZE -fsanitize=thread)
  elseif(CSC_SANITIZER STREQUAL "address")
    set(CSC_SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=undefined)
  else()
    message(FATAL_ERROR "CSC_SANITIZER='${CSC_SANITIZER}': expected thread or address")
  endif()
  if(NOT CSC_FUZZ)  # CSC_FUZZ added these already
    add_compile_options(${CSC_SANITIZE} -fno-omit-frame-pointer)
    add_link_options(${CSC_SANITIZE})
  endif()
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.2 REQUIRED)
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_package(Threads REQUIRED)

# Build time (CI builds everything from scratch on 2 cores): most of a translation unit's time
# is spent parsing Eigen, the standard library and GoogleTest, so the heavy libraries and the
# tests use precompiled headers; gold links the many debug-info executables faster than bfd.
option(CSC_PRECOMPILED_HEADERS "Precompile the common heavy headers (Eigen, std, GoogleTest)" ON)
set(CSC_PCH_HEADERS <Eigen/Dense> <algorithm> <cmath> <complex> <functional> <map> <memory> <string> <vector>)
# Debug info in separate .dwo files (DWARF fission): every executable links most of the static
# libraries, and with the debug info inside the objects each of the ~65 executables was ~270 MB
# that the linker copied (18 GB per build, most of the link time). With -gsplit-dwarf the
# linker only sees skeletons; gdb reads the .dwo files next to the objects in the build tree.
option(CSC_SPLIT_DWARF "Keep debug info in .dwo files beside the objects (-gsplit-dwarf)" ON)
if(CSC_SPLIT_DWARF AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang" AND NOT CSC_FUZZ)
  add_compile_options($<$<CONFIG:RelWithDebInfo,Debug>:-gsplit-dwarf>)
endif()
include(CheckLinkerFlag)
check_linker_flag(CXX -fuse-ld=gold CSC_HAVE_GOLD)
if(CSC_HAVE_GOLD)
  add_link_options(-fuse-ld=gold)
endif()

# Warnings for our own code only (generated DDS code is compiled with the defaults).
set(CSC_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wconversion -Wno-sign-conversion)

# Our headers: src/ in the build tree, <prefix>/include/csc_teleop once installed
# (cmake/install.cmake), so `#include "design/csc_bilateral.hpp"` works in both.
include(GNUInstallDirs)
set(CSC_SRC_INCLUDE $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/csc_teleop>)

add_subdirectory(idl)
add_subdirectory(src)
add_subdirectory(nodes)
# Instrumented builds compile at -O1 (scripts/sanitize), except the numeric libraries: Eigen
# at -O1 leaves its block and evaluator layers uninlined, and under ASan a 3x1 design took
# 40 times its g++ -O2 time (csc-design config/ch10_3x1.yaml: 22 s against 0.54 s), which
# the trial loader pays in every test that loads a file.
if(CSC_SANITIZER OR CSC_FUZZ)
  foreach(t csc_model csc_design csc_control)
    target_compile_options(${t} PRIVATE -O2)
  endforeach()
endif()

include(cmake/install.cmake)

if(CSC_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(CSC_FUZZ)
  add_subdirectory(fuzz)
endif()
if(CSC_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
