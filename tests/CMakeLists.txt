# One folder per module, tests/<module>/. Each test registers with CTest via gtest_discover_tests.
include(GoogleTest)

# Build time (docs/performance.md "Build and CI"): the tests' own code is compiled at -O1 in the
# release build, as the sanitizer build compiles everything. The code under test keeps its -O3 (it
# is built in its own folders, as shipped); only assertions, fixtures and set-up lose optimisation
# they never needed, and -O3 codegen of GoogleTest's macros was most of a test file's compile time
# (tests/wire/test_cobs.cpp: 9.1 s at -O3, 6.7 s at -O1). Not -O0: Eigen's SSE prefetches then
# do not compile against a precompiled header.
# At -O1 GCC 12 reports -Warray-bounds / -Wstringop-overflow / -Wrestrict inside libstdc++'s
# std::string for `std::string("'") + path + "' "` (GCC bugs 105329, 105651: the flow analysis
# sees the small-string buffer without the length check); off for test code only.
if(CMAKE_BUILD_TYPE STREQUAL "Release")
  add_compile_options(-O1 $<$<CXX_COMPILER_ID:GNU>:-Wno-array-bounds$<SEMICOLON>-Wno-stringop-overflow$<SEMICOLON>-Wno-restrict>)
endif()

# One precompiled GoogleTest/JSON/fmt header, reused by every C++-only test executable (same
# flags in one build; the per-target -D paths do not appear in these headers).
if(RIG_PCH)
  add_library(rig_test_pch STATIC pch_anchor.cpp)
  target_link_libraries(rig_test_pch PRIVATE rig_warnings GTest::gtest nlohmann_json::nlohmann_json fmt::fmt)
  target_precompile_headers(rig_test_pch PRIVATE <gtest/gtest.h> <nlohmann/json.hpp> <fmt/format.h> <filesystem>
                            <string> <vector>)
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
        target_precompile_headers(${t} REUSE_FROM rig_test_pch)
      endforeach()
    endif()
  endif()
endforeach()
