# emulator_tests drives the real vc33-emu process over a pty / TCP with the real wire codec, and
# checks its FILTERED outputs against the filter core run in this process on the same words: the
# good board (test_emulator.cpp) and every --defect / --realtime (test_defects.cpp).
# emulator_board_tests runs the board library (vc33_board) in-process where exact checks need a
# clock of the test's own (--realtime release times) or the library's API (defect parsing).
if(NOT TARGET vc33-emu)
  return()
endif()
add_executable(emulator_tests test_emulator.cpp test_defects.cpp)
target_link_libraries(emulator_tests PRIVATE dsp_wire dsp_firmware_kf dsp_filter dsp_filter_host dsp_c3x hostio GTest::gtest_main rig_warnings)
target_compile_definitions(emulator_tests PRIVATE VC33_EMU_PATH="$<TARGET_FILE:vc33-emu>")
add_dependencies(emulator_tests vc33-emu)
gtest_discover_tests(emulator_tests DISCOVERY_TIMEOUT 60)

add_executable(emulator_board_tests test_board.cpp)
target_link_libraries(emulator_board_tests PRIVATE vc33_board dsp_filter_host GTest::gtest_main rig_warnings)
gtest_discover_tests(emulator_board_tests DISCOVERY_TIMEOUT 60)
