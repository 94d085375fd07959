# rig_db: the SQLite results database (runs, metrics, streams, boards, scenarios), the run ->
# JSON conversion shared by `rig runs` and `rig run --json`, and the plain run view the reports
# render (run_view). See docs/database.md, docs/reports.md.
find_package(ZLIB REQUIRED)
file(GLOB RIG_DB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(rig_db STATIC ${RIG_DB_SOURCES})
add_library(rig::db ALIAS rig_db)
rig_module_headers(rig_db rig/db)
target_link_libraries(rig_db
  PUBLIC rig::support nlohmann_json::nlohmann_json
  # SQLite stays inside: results_db.hpp declares sqlite3 only as a type (handle(), for tools and tests).
  PRIVATE SQLite::SQLite3 dsp_c3x rig_warnings fmt::fmt ZLIB::ZLIB tomlplusplus::tomlplusplus)
