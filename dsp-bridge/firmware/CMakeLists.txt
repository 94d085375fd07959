# dsp_firmware: the board firmware (C89, no heap, no I/O beyond fw_hal.h): protocol handling,
# reply cache, filter dispatch. dsp_firmware_kf binds the filter core's host arithmetics
# (c3x model, ieee32, double) to it, and the board's native binding fw_kf_ops_nat too
# (FW_KF_OPS_NATIVE: kf_nat in the host's IEEE single, so the table the board links is compiled
# and tested). fw_main() (FW_BOARD_MAIN) is for the board toolchain only. Docs: docs/emulator.md.
rig_numeric_code()  # cmake/rig_module.cmake: -O1 in the Sanitize build
add_library(dsp_firmware STATIC fw_main.c)
add_library(dsp::firmware ALIAS dsp_firmware)
target_include_directories(dsp_firmware PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dsp_firmware PUBLIC dsp_wire dsp_platform PRIVATE rig_warnings)
# Strict C89: catch C99-isms the TI compiler would reject.
target_compile_options(dsp_firmware PRIVATE $<$<C_COMPILER_ID:GNU,Clang>:-pedantic -Wdeclaration-after-statement>)

# The filter core's library (owned by dsp-bridge/filter).
add_library(dsp_firmware_kf STATIC fw_kf_ops.c)
add_library(dsp::firmware_kf ALIAS dsp_firmware_kf)
target_link_libraries(dsp_firmware_kf PUBLIC dsp_firmware dsp_filter PRIVATE rig_warnings)
target_compile_definitions(dsp_firmware_kf PUBLIC FW_KF_OPS_NATIVE=1)
target_compile_options(dsp_firmware_kf PRIVATE $<$<C_COMPILER_ID:GNU,Clang>:-pedantic -Wdeclaration-after-statement>)
