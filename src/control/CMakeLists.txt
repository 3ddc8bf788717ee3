# Runtime control laws (noexcept, allocation-free), their offline closed-loop checks, and the
# architectures selectable by name (control/architectures/<name>.cpp, picked up here and by
# architecture.cpp) and the parts they are assembled from (architecture_kit).
file(GLOB _architectures CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/architectures/*.cpp)
add_library(csc_control STATIC csc_bilateral_law.cpp closed_loop.cpp loop_analysis.cpp
  architecture.cpp architecture_kit.cpp operator_law.cpp ${_architectures})
target_include_directories(csc_control PUBLIC ${CSC_SRC_INCLUDE})
target_link_libraries(csc_control PUBLIC Eigen3::Eigen csc_config csc_design)
target_compile_options(csc_control PRIVATE ${CSC_WARNINGS})
if(CSC_PRECOMPILED_HEADERS)
  target_precompile_headers(csc_control PRIVATE ${CSC_PCH_HEADERS})
endif()
