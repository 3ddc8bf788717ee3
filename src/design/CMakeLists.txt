# Offline design: gain computation per architecture, delay-system analysis, the root finder,
# LMIs (DSDP) and tuning (NLopt). Every .cpp here is part of the library.
find_package(NLopt REQUIRED)
find_library(DSDP_LIBRARY NAMES dsdp REQUIRED)
find_path(DSDP_INCLUDE_DIR dsdp5.h PATH_SUFFIXES dsdp REQUIRED)
file(GLOB _design_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(csc_design STATIC ${_design_sources})
target_include_directories(csc_design PUBLIC ${CSC_SRC_INCLUDE})
target_include_directories(csc_design SYSTEM PRIVATE ${DSDP_INCLUDE_DIR})
target_link_libraries(csc_design PUBLIC Eigen3::Eigen csc_config csc_model NLopt::nlopt ${DSDP_LIBRARY})
target_compile_options(csc_design PRIVATE ${CSC_WARNINGS})
if(CSC_PRECOMPILED_HEADERS)
  target_precompile_headers(csc_design PRIVATE ${CSC_PCH_HEADERS})
endif()
