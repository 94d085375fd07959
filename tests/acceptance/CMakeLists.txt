# The board-acceptance set (scenarios/acceptance/) against every defective emulator and both bad
# designs: the real rig binary and real vc33-emu processes. Each case is its own CTest test.
add_executable(acceptance_test_acceptance test_acceptance.cpp)
target_link_libraries(acceptance_test_acceptance PRIVATE rig_warnings GTest::gtest_main fmt::fmt nlohmann_json::nlohmann_json)
target_compile_definitions(acceptance_test_acceptance PRIVATE RIG_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  RIG_BINARY="$<TARGET_FILE:rig>" RIG_EMULATOR="$<TARGET_FILE:vc33-emu>")
add_dependencies(acceptance_test_acceptance rig vc33-emu)
gtest_discover_tests(acceptance_test_acceptance DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)
