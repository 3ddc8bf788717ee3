add_library(csc_config STATIC value.cpp section.cpp utf8.cpp)
target_include_directories(csc_config PUBLIC ${CSC_SRC_INCLUDE})
target_link_libraries(csc_config PUBLIC yaml-cpp)
target_compile_options(csc_config PRIVATE ${CSC_WARNINGS})
