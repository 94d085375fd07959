# vc33-emu: the board firmware running in a host process, served over a pty or TCP
# (Boost.Asio; pty, raw tty and TCP set-up from hostio/, shared with drivers/), so the host driver
# and the rig can be tested without a board. docs/emulator.md.
# vc33_board: the emulated board (firmware + filter core over a byte-buffer HAL), no I/O of its
# own, so tests can run the very board code in-process as well as behind vc33-emu's pty or TCP.
add_library(vc33_board STATIC board.cpp defects.cpp)
add_library(dsp::vc33_board ALIAS vc33_board)
target_include_directories(vc33_board PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vc33_board PUBLIC dsp_firmware_kf dsp_firmware dsp_wire dsp_c3x spdlog::spdlog fmt::fmt
  PRIVATE rig_warnings)

add_executable(vc33-emu main.cpp link.cpp)
target_link_libraries(vc33-emu PRIVATE vc33_board hostio Boost::headers
  CLI11::CLI11 spdlog::spdlog fmt::fmt Threads::Threads rig_warnings)
target_compile_definitions(vc33-emu PRIVATE VC33_EMU_VERSION="${RIG_VERSION_STRING}")
