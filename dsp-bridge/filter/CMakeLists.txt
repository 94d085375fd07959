# dsp_filter: the board's per-sample Kalman filter (kf_core.c, C89) built in four arithmetics
# that coexist in one host binary: kf_dbl_ (double reference), kf_f32_ (IEEE single),
# kf_c3x_ (TMS320C3x model through dsp_c3x) and kf_nat_, the board's own build (with TI's
# compiler float = C3x float and ST's LV/LUF latch the faults; here IEEE single with a portable
# overflow/underflow check per operation, tested in tests/filter/test_kf_native.cpp). The same
# C89 flags for all: a C89 slip in the board code shows up here, not at TI. dsp_filter_host: the C++ host side
# (filter design, reference and modelled runners, closed-form dynamic response). kf_fast.cpp: the host-only fast exact loops
# of the fixed-gain phase behind kf_<v>_run (C++20; never part of the board build).
# Docs: docs/filter.md.
rig_numeric_code()  # cmake/rig_module.cmake: -O1 in the Sanitize build
add_library(dsp_filter STATIC kf_dbl.c kf_f32.c kf_c3x.c kf_nat.c kf_fast.cpp)
add_library(dsp::filter ALIAS dsp_filter)
target_include_directories(dsp_filter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dsp_filter PUBLIC dsp_c3x dsp_platform PRIVATE rig_warnings)
target_compile_options(dsp_filter PRIVATE
  $<$<AND:$<COMPILE_LANGUAGE:C>,$<C_COMPILER_ID:GNU,Clang>>:-pedantic -Wdeclaration-after-statement>)

add_library(dsp_filter_host STATIC kf_host.cpp kf_response.cpp)
add_library(dsp::filter_host ALIAS dsp_filter_host)
target_include_directories(dsp_filter_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dsp_filter_host PUBLIC dsp_filter Eigen3::Eigen PRIVATE rig_warnings)
