# dsp-bridge: everything that runs on the board, plus the emulator that runs it on the host.
# Knows nothing of drivers/ or rig/.
add_library(dsp_platform INTERFACE)
target_include_directories(dsp_platform INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/platform)

foreach(sub c3x wire filter firmware emulator)
  add_subdirectory(${sub})
endforeach()
