# libFuzzer targets for the rig's file readers: the CSV record reader, the scenario loader and the
# drift-model reader (like tests/wire's fuzz_wire_decoder). The normal build uses g++, so they are
# compiled by clang++ directly, with ASan + UBSan + fuzzer coverage, toml++ instrumented too
# (toml_impl.cpp), libfmt/OpenSSL/SQLite/zlib from Debian. Each runs for a few seconds in CTest
# from a small committed seed corpus (corpus/<target>/, plus the shipped scenarios for the
# loader); new inputs go to a work folder in the build tree, the seeds stay as committed.
#
# Built once: in the normal build, not again in the RIG_SANITIZE one (the targets carry their own
# sanitizers), to keep CI within its budget. Skipped with a message when clang++ cannot link a
# libFuzzer binary.
if(RIG_SANITIZE)
  message(STATUS "fuzz: the libFuzzer targets are built by the non-sanitizer build only")
  return()
endif()
find_program(RIG_CLANGXX NAMES clang++-14 clang++)
set(RIG_FUZZ_OK OFF)
if(RIG_CLANGXX)
  set(probe ${CMAKE_CURRENT_BINARY_DIR}/fuzz_probe.cpp)
  file(WRITE ${probe} "#include <cstddef>\n#include <cstdint>\n#include <string>\nextern \"C\" int LLVMFuzzerTestOneInput(const std::uint8_t* d, std::size_t n) { return std::string(reinterpret_cast<const char*>(d), n).empty(); }\n")
  execute_process(COMMAND ${RIG_CLANGXX} -std=c++20 -fsanitize=fuzzer,address,undefined ${probe}
                          -o ${CMAKE_CURRENT_BINARY_DIR}/fuzz_probe
                  RESULT_VARIABLE probe_rc OUTPUT_QUIET ERROR_QUIET)
  if(probe_rc EQUAL 0)
    set(RIG_FUZZ_OK ON)
  endif()
endif()
if(NOT RIG_FUZZ_OK)
  message(STATUS "fuzz: clang++ with the libFuzzer runtime not found: fuzz_csv_record, fuzz_scenario, fuzz_model_file skipped")
  return()
endif()

set(src ${CMAKE_SOURCE_DIR})
get_target_property(eigen_include Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
set(fuzz_flags -std=c++20 -O1 -g1 -fno-omit-frame-pointer -fsanitize=fuzzer-no-link,address,undefined
    -fno-sanitize-recover=undefined -fno-fast-math -ffp-contract=off -DTOML_HEADER_ONLY=0 -DTOML_SHARED_LIB=0
    -I${src} -I${src}/dsp-bridge/wire -I${src}/dsp-bridge/platform -I${src}/dsp-bridge/c3x -I${eigen_include})
set(obj_dir ${CMAKE_CURRENT_BINARY_DIR}/obj)
file(MAKE_DIRECTORY ${obj_dir})

# One object per source, shared by the targets that need it.
# toml++ 3.3.0 as Debian ships it has three known faults the fuzzers stop at within seconds, all
# outside the rig (each also listed in docs/scenarios.md, "Limits"):
#   - parse_key() asserts a precondition its table-header parser can break ("[[[1]]]", "[\n[a]";
#     marzer/tomlplusplus PR #301);
#   - is_non_ascii_horizontal_whitespace() reaches TOML_UNREACHABLE for most non-ASCII code points
#     where the parser looks for whitespace, e.g. "bias = 2.5" followed by a degree sign (issues
#     #190, #295, fixed by PR #305 after 3.3.0);
#   - its formatter casts a negative log10 to size_t when it lays out arrays of numbers below 1
#     (PR #276; only the line wrapping of a written model file depends on it).
# Debian's library is built with NDEBUG and -O2, and on each of these inputs `rig scenario check`
# reports a TOML syntax error (tests/robust/test_cli_text.cpp checks the first two). Here its
# asserts are compiled out and the unreachable and float-cast checks are off for its
# implementation file, so the fuzzers keep looking at the rig's own code.
list(APPEND fuzz_flags "-DTOML_ASSERT(expr)=((void)0)")
set(extra_flags_tests/fuzz/toml_impl.cpp -fno-sanitize=float-cast-overflow,unreachable)

function(rig_fuzz_object source out_var)
  string(REPLACE "/" "_" stem ${source})
  set(obj ${obj_dir}/${stem}.o)
  add_custom_command(OUTPUT ${obj}
    COMMAND ${CMAKE_CXX_COMPILER_LAUNCHER} ${RIG_CLANGXX} ${fuzz_flags} ${extra_flags_${source}} -MD -MF ${obj}.d
            -c ${src}/${source} -o ${obj}
    DEPENDS ${src}/${source} DEPFILE ${obj}.d
    COMMENT "clang++ (fuzz) ${source}" VERBATIM)
  set(${out_var} ${obj} PARENT_SCOPE)
endfunction()

set(support_sources rig/support/input_limits.cpp rig/support/output_file.cpp rig/support/text.cpp tests/fuzz/toml_impl.cpp)
# record_io uses stats (median) and so autocovariance (FFTW); results_db the C3x decoder.
set(record_sources rig/analysis/record_io.cpp rig/analysis/stats.cpp rig/analysis/autocovariance.cpp)
set(target_sources_fuzz_csv_record tests/fuzz/fuzz_csv_record.cpp ${record_sources})
set(target_sources_fuzz_model_file tests/fuzz/fuzz_model_file.cpp rig/analysis/model_file.cpp ${record_sources}
    rig/analysis/synth.cpp rig/analysis/rng.cpp)
set(target_sources_fuzz_scenario tests/fuzz/fuzz_scenario.cpp rig/core/scenario.cpp rig/core/metric_registry.cpp
    drivers/board_types.cpp dsp-bridge/wire/wire_names.c rig/db/criterion_text.cpp ${record_sources})

foreach(target fuzz_csv_record fuzz_model_file fuzz_scenario)
  set(objs)
  foreach(s ${target_sources_${target}} ${support_sources})
    rig_fuzz_object(${s} obj)
    list(APPEND objs ${obj})
  endforeach()
  set(bin ${CMAKE_BINARY_DIR}/bin/${target})
  add_custom_command(OUTPUT ${bin}
    COMMAND ${RIG_CLANGXX} -fsanitize=fuzzer,address,undefined ${objs} -lfmt -lcrypto -lsqlite3 -lz -lfftw3 -o ${bin}
    DEPENDS ${objs} COMMENT "clang++ libFuzzer: ${target}" VERBATIM)
  add_custom_target(${target} ALL DEPENDS ${bin})

  set(work ${CMAKE_CURRENT_BINARY_DIR}/work_${target})
  set(seeds ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target})
  set(extra_seeds)
  if(target STREQUAL "fuzz_scenario")
    set(extra_seeds ${src}/scenarios ${src}/scenarios/nightly)
  endif()
  file(MAKE_DIRECTORY ${work})
  add_test(NAME ${target}_bounded
    COMMAND ${bin} -max_total_time=5 -seed=1 -max_len=4096 -rss_limit_mb=1024 -timeout=10
            -artifact_prefix=${CMAKE_CURRENT_BINARY_DIR}/artifact_${target}_ ${work} ${seeds} ${extra_seeds}
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(${target}_bounded PROPERTIES TIMEOUT 120 COST 6)  # long ones first
endforeach()
