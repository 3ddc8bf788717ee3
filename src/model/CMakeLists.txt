# Continuous dynamics of the plants (single joints Eq 6.1/6.2 with nonlinear terms, Qube-Servo 2,
# the Touch held by a hand, multi-link arms), environments, and the fixed-step RK4 they use.
# Every .cpp here is part of the library; two_link_arm_keys reads an arm's trial-file keys (config/).
file(GLOB _model_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(csc_model STATIC ${_model_sources})
target_include_directories(csc_model PUBLIC ${CSC_SRC_INCLUDE})
target_link_libraries(csc_model PUBLIC Eigen3::Eigen csc_config)
target_compile_options(csc_model PRIVATE ${CSC_WARNINGS})
