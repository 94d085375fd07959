# dsp_c3x: TMS320C3x floating-point formats and arithmetic model (C89, integer-only arithmetic,
# no heap, no I/O). Used by the filter's C3x variant, the emulator and the host tools.
# Spec and guide references: docs/c3x-float.md.
rig_numeric_code()  # cmake/rig_module.cmake: -O1 in the Sanitize build
add_library(dsp_c3x STATIC c3x_float.c)
add_library(dsp::c3x ALIAS dsp_c3x)
target_include_directories(dsp_c3x PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dsp_c3x PUBLIC dsp_platform PRIVATE rig_warnings)
# frexp/ldexp in the double conversions (exact scalings; the arithmetic itself is integer-only).
find_library(DSP_C3X_LIBM m)
if(DSP_C3X_LIBM)
  target_link_libraries(dsp_c3x PUBLIC ${DSP_C3X_LIBM})
endif()
# Strict C89: catch C99-isms the TI compiler would reject.
target_compile_options(dsp_c3x PRIVATE $<$<C_COMPILER_ID:GNU,Clang>:-pedantic -Wdeclaration-after-statement>)

# The same model forced onto its 32-bit-only code path (what the TI compiler builds), so the
# host tests cover both paths. Not for production use.
add_library(dsp_c3x_portable STATIC EXCLUDE_FROM_ALL c3x_float.c)
target_compile_definitions(dsp_c3x_portable PRIVATE C3X_PORTABLE_ONLY)
target_include_directories(dsp_c3x_portable PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dsp_c3x_portable PUBLIC dsp_platform PRIVATE rig_warnings)
if(DSP_C3X_LIBM)
  target_link_libraries(dsp_c3x_portable PUBLIC ${DSP_C3X_LIBM})
endif()
target_compile_options(dsp_c3x_portable PRIVATE $<$<C_COMPILER_ID:GNU,Clang>:-pedantic -Wdeclaration-after-statement>)
