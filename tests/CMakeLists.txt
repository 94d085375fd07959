# One folder per module, tests/<module>/. Each test registers with CTest via gtest_discover_tests.
include(GoogleTest)

# Build time (docs/performance.md "Build and CI"). The code under test keeps the flags it ships
# with (it is built in its own folders); the tests' own code - assertions, fixtures, set-up, which
# mostly start processes and read their output - is compiled at -O0 in the release build, and the
# numerical test folders (rig_numeric_code(): filter, C3x and analysis tests, which compute
# references over millions of samples) at -O1, as in the Sanitize build. -O3 codegen of
# GoogleTest's macros was most of a test file's compile time (tests/wire/test_cobs.cpp: 9.1 s at
# -O3, 6.7 s at -O1; tests/core/test_lab_cli.cpp 8.9 s at -O1, 6.6 s at -O0).
# At -O1 GCC 12 reports -Warray-bounds / -Wstringop-overflow / -Wrestrict inside libstdc++'s
# std::string for `std::string("'") + path + "' "` (GCC bugs 105329, 105651: the flow analysis
# sees the small-string buffer without the length check); off for test code only.
set(RIG_TEST_CODE ON)  # read by rig_numeric_code()
if(CMAKE_BUILD_TYPE STREQUAL "Release")
  add_compile_options(-O0 $<$<CXX_COMPILER_ID:GNU>:-Wno-array-bounds$<SEMICOLON>-Wno-stringop-overflow$<SEMICOLON>-Wno-restrict>)
endif()

# One precompiled GoogleTest/JSON/fmt header, reused by every C++-only test executable (same
# flags in one build; the per-target -D paths do not appear in these headers). A precompiled
# header is only reused under the optimisation level it was made with (at another one GCC rejects
# it and Eigen's SSE prefetch intrinsics no longer compile), so the numerical folders get their own.
if(RIG_PCH)
  set(rig_test_pch_headers <gtest/gtest.h> <nlohmann/json.hpp> <fmt/format.h> <filesystem> <string> <vector>)
  foreach(pch rig_test_pch rig_test_pch_numeric)
    add_library(${pch} STATIC pch_anchor.cpp)
    target_link_libraries(${pch} PRIVATE rig_warnings GTest::gtest nlohmann_json::nlohmann_json fmt::fmt)
    target_precompile_headers(${pch} PRIVATE ${rig_test_pch_headers})
  endforeach()
  target_compile_options(rig_test_pch_numeric PRIVATE ${RIG_NUMERIC_TEST_FLAGS})
endif()

file(GLOB RIG_TEST_DIRS LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${RIG_TEST_DIRS})
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
    if(RIG_PCH)
      get_property(targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
      foreach(t ${targets})
        get_target_property(type ${t} TYPE)
        get_target_property(libs ${t} LINK_LIBRARIES)
        get_target_property(srcs ${t} SOURCES)
        if(NOT type STREQUAL "EXECUTABLE" OR NOT libs MATCHES "GTest::")
          continue()
        endif()
        list(FILTER srcs EXCLUDE REGEX "\\.cpp$")
        if(srcs)  # C sources too: the C++ header cannot be reused for them
          continue()
        endif()
        # The header's own usage requirements (fmt's FMT_SHARED) must hold where it is reused.
        target_link_libraries(${t} PRIVATE nlohmann_json::nlohmann_json fmt::fmt)
        get_property(numeric DIRECTORY ${dir} PROPERTY RIG_NUMERIC_CODE)
        if(numeric)
          target_precompile_headers(${t} REUSE_FROM rig_test_pch_numeric)
        else()
          target_precompile_headers(${t} REUSE_FROM rig_test_pch)
        endif()
      endforeach()
    endif()
  endif()
endforeach()
