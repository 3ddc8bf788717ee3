# Live views and reports of a trial: the dashboard csc-launch serves and report.html.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CPPHTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
# Chart.js from Debian (libjs-chart.js): the page and the reports work without internet.
find_file(CSC_CHARTJS NAMES chart.umd.js chart.min.js PATHS /usr/share/javascript/chart.js NO_DEFAULT_PATH)
if(NOT CSC_CHARTJS)
  message(FATAL_ERROR "Chart.js not found in /usr/share/javascript/chart.js: apt install libjs-chart.js (scripts/setup)")
endif()

# The page's files compiled in (a rebuild follows their edits).
set(_assets dashboard.html dashboard.js plots.js report.html)
set(_asset_paths)
foreach(a ${_assets})
  list(APPEND _asset_paths ${CMAKE_CURRENT_SOURCE_DIR}/assets/${a})
endforeach()
string(REPLACE ";" "|" _asset_arg "${_asset_paths}")
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/dashboard_assets.cpp
  COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/generated/dashboard_assets.cpp
          "-DINPUTS=${_asset_arg}" -P ${PROJECT_SOURCE_DIR}/cmake/embed_assets.cmake
  DEPENDS ${_asset_paths} ${PROJECT_SOURCE_DIR}/cmake/embed_assets.cmake
  COMMENT "Embedding the dashboard's page" VERBATIM)

# report.html (every tool) apart from the web server (csc-launch only).
add_library(csc_report STATIC report_html.cpp ${CMAKE_CURRENT_BINARY_DIR}/generated/dashboard_assets.cpp)
target_link_libraries(csc_report PUBLIC csc_runtime nlohmann_json::nlohmann_json)
target_compile_definitions(csc_report PRIVATE CSC_CHARTJS_PATH="${CSC_CHARTJS}")
target_compile_options(csc_report PRIVATE ${CSC_WARNINGS})

add_library(csc_dashboard STATIC live_view.cpp dashboard_server.cpp)
target_link_libraries(csc_dashboard PUBLIC csc_report PRIVATE PkgConfig::CPPHTTPLIB)
target_compile_options(csc_dashboard PRIVATE ${CSC_WARNINGS})
