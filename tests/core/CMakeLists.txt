file(GLOB RIG_CORE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${RIG_CORE_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(core_${name} ${src})
  target_link_libraries(core_${name} PRIVATE rig_warnings rig::core GTest::gtest_main fmt::fmt nlohmann_json::nlohmann_json)
  target_compile_definitions(core_${name} PRIVATE RIG_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    RIG_SHARED_DIR="${CMAKE_SOURCE_DIR}/../shared" RIG_BINARY="$<TARGET_FILE:rig>"
    RIG_EMULATOR="$<$<TARGET_EXISTS:vc33-emu>:$<TARGET_FILE:vc33-emu>>")
  add_dependencies(core_${name} rig)
  if(name STREQUAL "test_run_inprocess")
    target_link_libraries(core_${name} PRIVATE dsp::vc33_board spdlog::spdlog)
  endif()
  gtest_discover_tests(core_${name} DISCOVERY_TIMEOUT 60)
endforeach()
