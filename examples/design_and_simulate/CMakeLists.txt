# An application OUTSIDE csc-teleop's build that uses the installed library:
#   cmake -S examples/design_and_simulate -B /tmp/ex -DCMAKE_PREFIX_PATH=<csc-teleop prefix>
#   cmake --build /tmp/ex && /tmp/ex/design_and_simulate <prefix>/share/csc_teleop/config/ch6_delay.yaml /tmp/ex/run
# tests/integration/test_install.cpp installs csc-teleop into a temporary prefix and does this.
cmake_minimum_required(VERSION 3.22)
project(design_and_simulate CXX)

find_package(csc_teleop 0.1 REQUIRED)
add_executable(design_and_simulate main.cpp)
target_compile_features(design_and_simulate PRIVATE cxx_std_20)
target_link_libraries(design_and_simulate PRIVATE csc_teleop::csc_runtime)
