# The run's phases on the paper scenario, CPU time each (docs/performance.md, "End to end"): where a
# `rig run scenarios/paper.toml` spends its time outside the link. Run: build/bin/bench_run_phases
add_executable(bench_run_phases bench_run_phases.cpp)
target_link_libraries(bench_run_phases PRIVATE rig_warnings rig::core benchmark::benchmark)
target_compile_definitions(bench_run_phases PRIVATE RIG_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
