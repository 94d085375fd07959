# Your own adversary (issue #19 item 8): rig-mitm sits between the rig and the real vc33-emu and
# lies on the board's behalf (docs/emulator.md section 10); adversary_tests runs the real rig
# binary on scenarios of the acceptance set through it, one CTest test per adversary.
if(NOT TARGET vc33-emu OR NOT TARGET rig)
  return()
endif()
add_executable(rig-mitm rig_mitm.cpp)
target_link_libraries(rig-mitm PRIVATE dsp_wire dsp_c3x hostio rig_warnings)
# It relays every byte of a 600 000-sample run: not at the tests' -O0.
target_compile_options(rig-mitm PRIVATE $<$<CONFIG:Release>:-O2>)

add_executable(adversary_tests test_adversary.cpp)
target_link_libraries(adversary_tests PRIVATE rig_warnings GTest::gtest_main fmt::fmt nlohmann_json::nlohmann_json)
target_compile_definitions(adversary_tests PRIVATE RIG_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  RIG_BINARY="$<TARGET_FILE:rig>" RIG_EMULATOR="$<TARGET_FILE:vc33-emu>" RIG_MITM="$<TARGET_FILE:rig-mitm>")
add_dependencies(adversary_tests rig vc33-emu rig-mitm)
# The sanitizer build runs the relay's own tests and one adversary of each class (the relay's code
# under ASan+UBSan on every kind of rewrite: words, HELLO, cycles, end state, faults, CONFIGURE,
# memory); the release build runs all of them. All 33 took 104 s of test time under ASan.
if(RIG_SANITIZE)
  set(mutants clean ulp_late hello_ieee32 cycles_zero reboot_at_end hide_error_numeric cfg_trend1_zero memorise)
  list(TRANSFORM mutants PREPEND "Mutants/Adversary.IsRejectedByTheDocumentedCriterion/")
  list(JOIN mutants ":" mutant_filter)
  gtest_discover_tests(adversary_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 240
    TEST_FILTER "AdversaryTable.*:RigMitm.*:${mutant_filter}")
else()
  gtest_discover_tests(adversary_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)
endif()
