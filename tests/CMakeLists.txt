include(GoogleTest)
# Everything a test may link.
add_library(csc_test_deps INTERFACE)
target_link_libraries(csc_test_deps INTERFACE GTest::gtest GTest::gtest_main GTest::gmock
  csc_config csc_model csc_design csc_control csc_transport csc_device csc_runtime csc_transport_fastdds csc_transport_cyclonedds yaml-cpp)
target_include_directories(csc_test_deps INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(csc_test_deps INTERFACE
  CSC_REFERENCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/reference"
  CSC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CSC_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_subdirectory(unit)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/integration/CMakeLists.txt)
  add_subdirectory(integration)
endif()
