include(GoogleTest)
# Everything a test may link.
add_library(csc_test_deps INTERFACE)
target_link_libraries(csc_test_deps INTERFACE GTest::gtest GTest::gtest_main GTest::gmock
  csc_config csc_model csc_design csc_control csc_transport csc_device csc_runtime csc_transport_fastdds csc_transport_cyclonedds yaml-cpp)
target_include_directories(csc_test_deps INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(csc_test_deps INTERFACE
  CSC_REFERENCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/reference"
  CSC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CSC_BINARY_DIR="${PROJECT_BINARY_DIR}"
  CSC_DEVICE_PLUGIN_RELDIR="${CSC_DEVICE_PLUGIN_RELDIR}")
# One precompiled header for every test executable (they all compile with csc_test_deps' flags
# only, so one PCH fits all): built once here, reused by each test (csc_test_pch()).
if(CSC_PRECOMPILED_HEADERS)
  # An executable (not an object library) so the header is compiled with -fPIE like the tests.
  add_executable(csc_test_pch pch_anchor.cpp)
  target_link_libraries(csc_test_pch PRIVATE csc_test_deps)
  target_precompile_headers(csc_test_pch PRIVATE ${CSC_PCH_HEADERS} <gtest/gtest.h> <yaml-cpp/yaml.h>
    <chrono> <filesystem> <fstream> <sstream> <thread>)
endif()
function(csc_test_pch target)
  if(CSC_PRECOMPILED_HEADERS)
    target_precompile_headers(${target} REUSE_FROM csc_test_pch)
  endif()
endfunction()
add_subdirectory(fake_vendor)
add_subdirectory(unit)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/integration/CMakeLists.txt)
  add_subdirectory(integration)
endif()
if(CSC_SANITIZER STREQUAL "thread")
  add_subdirectory(sanitizers)
endif()

# The docs check: every relative link of README.md and docs/*.md resolves; every ```sh block of
# them runs against this build tree (or, marked `<!-- not run: reason -->`, is verified against the
# binaries' --help and the trial loader). It runs in a network namespace of its own holding only
# lo (root; 77 = skipped, loudly, without it). See tests/docs/check_docs.py.
add_test(NAME docs.check
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/docs/check_docs.py --build ${PROJECT_BINARY_DIR}
          --source ${PROJECT_SOURCE_DIR})
set_tests_properties(docs.check PROPERTIES LABELS docs RUN_SERIAL TRUE TIMEOUT 300 SKIP_RETURN_CODE 77)
