# Your own adversary (issue #19 item 8): rig-mitm sits between the rig and the real vc33-emu and
# lies on the board's behalf (docs/emulator.md section 10); adversary_tests runs the real rig
# binary on scenarios of the acceptance set through it.
if(NOT TARGET vc33-emu OR NOT TARGET rig)
  return()
endif()
add_executable(rig-mitm rig_mitm.cpp)
target_link_libraries(rig-mitm PRIVATE dsp_wire dsp_c3x hostio rig_warnings)
# It relays every byte of a 600 000-sample run: not at the tests' -O0.
target_compile_options(rig-mitm PRIVATE $<$<CONFIG:Release>:-O2>)

