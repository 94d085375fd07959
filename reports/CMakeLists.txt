# rig_reports: self-contained HTML run and trend reports (inline SVG plots from a small SVG writer
# of our own, laid out with the plot font's metrics), and PDF/screenshot rendering through headless
# Chromium. See docs/reports.md.
file(GLOB RIG_REPORTS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(rig_reports STATIC ${RIG_REPORTS_SOURCES})
add_library(rig::reports ALIAS rig_reports)
rig_module_headers(rig_reports reports)
# Reports render rig/db's run view (rig/db/run_view.hpp) and nothing else of the rig: no SQL, no
# scenario parsing, no analysis of their own.
target_link_libraries(rig_reports
  PUBLIC rig_db rig_support nlohmann_json::nlohmann_json
  PRIVATE rig_warnings fmt::fmt)
