# Fake vendor libraries for the vendor drivers' tests: libHD.so (OpenHaptics HD) and libhil.so
# (Quanser HIL) with the documented signatures, recording the calls they receive. Built into
# <build>/tests/fake_vendor under the vendors' own file names, so a node finds them by the
# drivers' default names through LD_LIBRARY_PATH as it would find the real ones.
set(CSC_FAKE_VENDOR_DIR ${PROJECT_BINARY_DIR}/tests/fake_vendor)
foreach(lib HD hil)
  string(TOLOWER ${lib} _src)
  add_library(csc_fake_${_src} MODULE fake_${_src}.c)
  set_target_properties(csc_fake_${_src} PROPERTIES OUTPUT_NAME ${lib} PREFIX lib
    LIBRARY_OUTPUT_DIRECTORY ${CSC_FAKE_VENDOR_DIR} C_VISIBILITY_PRESET hidden)
  target_compile_options(csc_fake_${_src} PRIVATE -Wall -Wextra -Werror)
  target_link_libraries(csc_fake_${_src} PRIVATE m pthread)
endforeach()
