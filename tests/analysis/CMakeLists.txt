# One test executable per test_*.cpp, so one file mid-edit never blocks the others.
rig_numeric_code()  # cmake/rig_module.cmake: -O1 in the Sanitize build
file(GLOB RIG_ANALYSIS_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${RIG_ANALYSIS_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(analysis_${name} ${src})
  target_link_libraries(analysis_${name} PRIVATE rig_warnings rig::analysis GTest::gtest_main)
  target_compile_definitions(analysis_${name} PRIVATE RIG_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    RIG_SHARED_DIR="${CMAKE_SOURCE_DIR}/../shared")
  gtest_discover_tests(analysis_${name} DISCOVERY_TIMEOUT 60)
endforeach()
# CLI-level tests run the real `rig` binary, whose path is baked in; build it first.
if(TARGET rig AND TARGET analysis_test_cli)
  add_dependencies(analysis_test_cli rig)
  target_compile_definitions(analysis_test_cli PRIVATE RIG_CLI_PATH="$<TARGET_FILE:rig>")
  target_link_libraries(analysis_test_cli PRIVATE nlohmann_json::nlohmann_json)
endif()
# The dynamics kernels are checked against the configured filter's closed form (dsp-bridge).
if(TARGET analysis_test_dynamics)
  target_link_libraries(analysis_test_dynamics PRIVATE dsp::filter_host)
endif()
