# dsp_wire: the board link's vocabulary and frame format (C89, no heap, no I/O). Shared by firmware, emulator
# and host driver. Spec: docs/protocol.md.
add_library(dsp_wire STATIC wire.c wire_names.c)
add_library(dsp::wire ALIAS dsp_wire)
target_include_directories(dsp_wire PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dsp_wire PUBLIC dsp_platform PRIVATE rig_warnings)
# Strict C89: catch C99-isms the TI compiler would reject.
target_compile_options(dsp_wire PRIVATE $<$<C_COMPILER_ID:GNU,Clang>:-pedantic -Wdeclaration-after-statement>)
