# Filter core speed beside a naive steady-gain loop (targets: double reference >= 150 M samples/s,
# C3x-modelled >= 20 M samples/s, paper form, 1e6 samples, one core; the program prints a summary
# with ratios). Figures: docs/performance.md, "Filter". Run: build/bin/bench_filter
add_executable(bench_filter bench_filter.cpp)
target_link_libraries(bench_filter PRIVATE rig_warnings dsp_filter_host dsp_filter dsp_c3x benchmark::benchmark)
