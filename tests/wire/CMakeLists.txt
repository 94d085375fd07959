# Wire format tests: one GoogleTest executable per test_*.cpp; the doc-vector test parses
# docs/protocol.md; a bounded libFuzzer run of the decoder when clang is available.
file(GLOB RIG_WIRE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
set(RIG_PROTOCOL_MD ${CMAKE_SOURCE_DIR}/docs/protocol.md)
foreach(src ${RIG_WIRE_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(wire_${name} ${src})
  target_link_libraries(wire_${name} PRIVATE rig_warnings dsp::wire Boost::headers GTest::gtest_main)
  target_compile_definitions(wire_${name} PRIVATE RIG_PROTOCOL_MD="${RIG_PROTOCOL_MD}")
  gtest_discover_tests(wire_${name} DISCOVERY_TIMEOUT 60)
endforeach()

# ---- libFuzzer: the normal build uses g++, so the fuzzer is compiled by clang directly ----
# With its own flags (ASan+UBSan+fuzzer) in whichever build: the RIG_SANITIZE build would compile
# and run the identical binary on the identical seed corpus for another 20 s, so, like the fuzz
# targets of tests/fuzz, it is built and run by the normal build only.
find_program(RIG_CLANG NAMES clang-14 clang)
if(RIG_SANITIZE)
  set(RIG_CLANG OFF)
endif()
set(RIG_WIRE_FUZZ_OK OFF)
if(RIG_CLANG)
  # libFuzzer needs clang's runtime (libclang-rt-*-dev): probe once at configure time.
  set(probe ${CMAKE_CURRENT_BINARY_DIR}/fuzz_probe.c)
  file(WRITE ${probe} "#include <stddef.h>\nint LLVMFuzzerTestOneInput(const unsigned char *d, size_t n) { (void)d; (void)n; return 0; }\n")
  execute_process(COMMAND ${RIG_CLANG} -fsanitize=fuzzer,address,undefined ${probe} -o ${CMAKE_CURRENT_BINARY_DIR}/fuzz_probe
    RESULT_VARIABLE probe_rc OUTPUT_QUIET ERROR_QUIET)
  if(probe_rc EQUAL 0)
    set(RIG_WIRE_FUZZ_OK ON)
  endif()
endif()

if(RIG_WIRE_FUZZ_OK)
  set(wire_dir ${CMAKE_SOURCE_DIR}/dsp-bridge/wire)
  set(fuzz_bin ${CMAKE_BINARY_DIR}/bin/fuzz_wire_decoder)
  add_custom_command(OUTPUT ${fuzz_bin}
    COMMAND ${RIG_CLANG} -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
            -std=c99 -Wall -Wextra -I${wire_dir} -I${CMAKE_SOURCE_DIR}/dsp-bridge/platform
            ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_wire_decoder.c ${wire_dir}/wire.c -o ${fuzz_bin}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_wire_decoder.c ${wire_dir}/wire.c ${wire_dir}/wire.h
            ${CMAKE_SOURCE_DIR}/dsp-bridge/platform/dsp_types.h
    COMMENT "clang libFuzzer: fuzz_wire_decoder" VERBATIM)
  add_custom_target(fuzz_wire_decoder ALL DEPENDS ${fuzz_bin})

  add_executable(wire_make_corpus make_corpus.cpp)
  target_link_libraries(wire_make_corpus PRIVATE rig_warnings)
  set(seed_dir ${CMAKE_CURRENT_BINARY_DIR}/fuzz_seed)
  set(work_dir ${CMAKE_CURRENT_BINARY_DIR}/fuzz_work)
  add_test(NAME wire_fuzz_corpus COMMAND wire_make_corpus ${RIG_PROTOCOL_MD} ${seed_dir} ${work_dir})
  set_tests_properties(wire_fuzz_corpus PROPERTIES FIXTURES_SETUP wire_fuzz_corpus)
  # New inputs go to the first (work) directory; the seeds stay as generated.
  add_test(NAME wire_fuzz_bounded
    COMMAND ${fuzz_bin} -max_total_time=20 -seed=1 -max_len=2048 -rss_limit_mb=1024
            -artifact_prefix=${CMAKE_CURRENT_BINARY_DIR}/fuzz_artifact_ ${work_dir} ${seed_dir}
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  # COST: the longest tests start first (a fresh build has no CTest timing data to order by).
  set_tests_properties(wire_fuzz_bounded PROPERTIES FIXTURES_REQUIRED wire_fuzz_corpus TIMEOUT 120 COST 20)
else()
  message(STATUS "wire: fuzz_wire_decoder and wire_fuzz_bounded: built by the normal build only, and only where clang has the libFuzzer runtime")
endif()

# The same code under dsp_types.h's C3x type model (bytes in words wider than 8 bits).
add_library(wire_wide_types_lib STATIC ${CMAKE_SOURCE_DIR}/dsp-bridge/wire/wire.c)
target_include_directories(wire_wide_types_lib PUBLIC ${CMAKE_SOURCE_DIR}/dsp-bridge/wire)
target_link_libraries(wire_wide_types_lib PUBLIC dsp_platform PRIVATE rig_warnings)
target_compile_definitions(wire_wide_types_lib PUBLIC _TMS320C33)
add_executable(wire_wide_types_test wide_types_test.cpp)
target_link_libraries(wire_wide_types_test PRIVATE rig_warnings wire_wide_types_lib GTest::gtest_main)
gtest_discover_tests(wire_wide_types_test DISCOVERY_TIMEOUT 60)
