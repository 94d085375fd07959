# The board-acceptance set (scenarios/acceptance/) against every defective emulator and both bad
# designs: the real rig binary and real vc33-emu processes. Each case is its own CTest test.
add_executable(acceptance_test_acceptance test_acceptance.cpp)
target_link_libraries(acceptance_test_acceptance PRIVATE rig_warnings GTest::gtest_main fmt::fmt nlohmann_json::nlohmann_json)
target_compile_definitions(acceptance_test_acceptance PRIVATE RIG_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  RIG_BINARY="$<TARGET_FILE:rig>" RIG_EMULATOR="$<TARGET_FILE:vc33-emu>")
add_dependencies(acceptance_test_acceptance rig vc33-emu)
# The sanitizer build runs the set through the rig's paths once each (a good board, a reboot, a
# wrong arithmetic, a wrong design; ASan+UBSan find what they find there), not every case of the
# matrix: the release build runs all 18, and the verdicts are the same code. Each case runs the
# six-file set, about 13 s under ASan: all of them and FreshExam (the seed's determinism, four runs
# of the set) took 260 s of the sanitizer part's 495 s (docs/performance.md "Build and CI").
if(RIG_SANITIZE)
  gtest_discover_tests(acceptance_test_acceptance DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 240
    TEST_FILTER "AcceptanceMatrix.*:Cases/AcceptanceSet.*/good_board:Cases/AcceptanceSet.*/resetting:Cases/AcceptanceSet.*/IEEE_754_board:Cases/AcceptanceSet.*/no_filtering:FreshExam.ASeed*")
else()
  gtest_discover_tests(acceptance_test_acceptance DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)
endif()
