# rig_core: scenarios, scoring and run orchestration (the harness itself).
file(GLOB RIG_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(rig_core STATIC ${RIG_CORE_SOURCES})
add_library(rig::core ALIAS rig_core)
rig_module_headers(rig_core rig/core)
target_link_libraries(rig_core
  PUBLIC rig::support rig::analysis rig::db rig::drivers dsp_platform dsp_c3x dsp_filter dsp_filter_host
  PRIVATE rig_warnings fmt::fmt tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)
