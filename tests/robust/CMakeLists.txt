# Nothing lost, nothing silently wrong (issue #12): the shared helpers of rig/support (unit tests),
# and the real `rig` binary against hostile and careless input (one test per finding; each says
# what the rig before this work did). RIG_TEST_RIG=/path/to/rig runs the CLI tests against another
# build, e.g. to see them fail on an older main.
file(GLOB RIG_ROBUST_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${RIG_ROBUST_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(robust_${name} ${src})
  target_link_libraries(robust_${name} PRIVATE rig_warnings rig::support rig::db rig::core GTest::gtest_main fmt::fmt
    nlohmann_json::nlohmann_json SQLite::SQLite3)
  target_compile_definitions(robust_${name} PRIVATE RIG_SOURCE_DIR="${CMAKE_SOURCE_DIR}" RIG_EXE="$<TARGET_FILE:rig>"
    RIG_EMULATOR="$<$<TARGET_EXISTS:vc33-emu>:$<TARGET_FILE:vc33-emu>>")
  add_dependencies(robust_${name} rig)
  if(TARGET vc33-emu)
    add_dependencies(robust_${name} vc33-emu)
  endif()
  gtest_discover_tests(robust_${name} DISCOVERY_TIMEOUT 60)
endforeach()
