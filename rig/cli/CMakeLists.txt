# The `rig` executable: main.cpp plus one cmd_*.cpp per command (each registers itself).
file(GLOB RIG_COMMAND_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
add_executable(rig main.cpp ${RIG_COMMAND_SOURCES})
# Only the files that print the version see it: a new commit must not recompile every command.
set_source_files_properties(main.cpp cmd_run.cpp PROPERTIES
  COMPILE_DEFINITIONS RIG_VERSION_STRING="${RIG_VERSION_STRING}" SKIP_UNITY_BUILD_INCLUSION ON)
rig_module_headers(rig rig/cli)
# The modules its row of the layer table names (docs/architecture.md "Layers").
target_link_libraries(rig PRIVATE rig_warnings rig::support rig::analysis rig::db rig::core rig::reports
  rig::drivers dsp_c3x CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json)
# The commands compile as unity sources (RIG_UNITY, top-level CMakeLists.txt): each command's own
# code lives in its own namespace (rig_cmd_<name>), so nothing of one reaches another; main.cpp and
# cmd_run.cpp carry the version define and stay separate.
