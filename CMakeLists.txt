cmake_minimum_required(VERSION 3.25)
project(gyro_drift_rig VERSION 0.1.0 LANGUAGES C CXX)

# Options are prefixed RIG_ so they never collide with a parent project's.
option(RIG_BUILD_TESTS      "Build the GoogleTest suites"                 ON)
option(RIG_BUILD_BENCH      "Build the Google Benchmark programs"         ON)
option(RIG_WARNINGS_AS_ERRORS "Treat compiler warnings as errors"          OFF)
option(RIG_SANITIZE         "Build with AddressSanitizer + UBSan"          OFF)
option(RIG_BUILD_FUZZERS    "Build libFuzzer targets (needs clang)"        OFF)
option(RIG_PCH              "Precompile the heavy third-party headers"     ON)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
# Board-side code is C89: TI's C3x compiler is C-only and pre-C99.
set(CMAKE_C_STANDARD 90)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

# Common warning/sanitizer flags, applied per target through rig_warnings.
add_library(rig_warnings INTERFACE)
target_compile_options(rig_warnings INTERFACE -Wall -Wextra
  $<$<BOOL:${RIG_WARNINGS_AS_ERRORS}>:-Werror>)
# Build type "Sanitize": line tables only (the stack traces need no more than line numbers). With
# clang (scripts/test.sh picks it for RIG_SANITIZE=1) at -O0, except numerical code at -O1
# (rig_numeric_code(), cmake/rig_module.cmake): clang at -O0 compiles the ASan+UBSan build in a
# third of GCC's -O1 time. GCC keeps -O1 throughout: at -O0 Eigen's SSE prefetch intrinsics do not
# compile against a precompiled header made at another level.
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  set(rig_sanitize_flags "-O0 -g1")
else()
  set(rig_sanitize_flags "-O1 -g1")
endif()
set(CMAKE_C_FLAGS_SANITIZE "${rig_sanitize_flags}" CACHE STRING "" FORCE)
set(CMAKE_CXX_FLAGS_SANITIZE "${rig_sanitize_flags}" CACHE STRING "" FORCE)
if(RIG_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  # GCC 12's flow analysis under ASan instrumentation reports -Wmaybe-uninitialized inside
  # libstdc++ (std::regex, std::function) where no variable is uninitialised; the release build
  # keeps the warning, the sanitizers themselves check the real thing at run time.
  target_compile_options(rig_warnings INTERFACE $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
  add_link_options(-fsanitize=address,undefined)
  # clang's `function` check (not in GCC's set) emits section differences clang 14 cannot assemble in
  # coroutine frames (dsp-bridge/emulator/link.cpp: "Cannot represent a difference across sections").
  add_compile_options($<$<COMPILE_LANG_AND_ID:CXX,Clang>:-fno-sanitize=function>)
endif()
# Boost 1.74 enables co_await for clang only with the Coroutines TS (<experimental/coroutine>, libc++);
# clang 14 has C++20 coroutines with libstdc++'s <coroutine>, which Asio then finds by itself.
add_compile_definitions($<$<COMPILE_LANG_AND_ID:CXX,Clang>:BOOST_ASIO_HAS_CO_AWAIT=1>)
# Linking with lld where the compiler can (build time: the ASan `rig` links in 0.5 s instead of
# 2.1 s with GNU ld; 100-odd test executables link in both builds). RIG_LLD=OFF keeps the default.
option(RIG_LLD "Link with lld when available" ON)
if(RIG_LLD)
  include(CheckLinkerFlag)
  check_linker_flag(CXX -fuse-ld=lld RIG_HAVE_LLD)
  if(RIG_HAVE_LLD)
    add_link_options(-fuse-ld=lld)
  endif()
endif()
# The host must compute what the target computes: no reassociation, no FMA contraction.
add_compile_options(-fno-fast-math $<$<COMPILE_LANGUAGE:C,CXX>:-ffp-contract=off>)

# ---- dependencies: Debian packages only, never vendored ----
find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Boost 1.74 REQUIRED)                 # Asio, CRC: header-only
find_package(Threads REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
pkg_check_modules(LIBSERIALPORT REQUIRED IMPORTED_TARGET libserialport)
if(RIG_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
endif()
if(RIG_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()

# Version string baked into binaries and stored with every run.
execute_process(COMMAND git describe --always --dirty --tags
  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} OUTPUT_VARIABLE RIG_GIT_DESCRIBE
  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT RIG_GIT_DESCRIBE)
  set(RIG_GIT_DESCRIBE "unknown")
endif()
set(RIG_VERSION_STRING "${PROJECT_VERSION}+${RIG_GIT_DESCRIBE}")

# ---- modules; dependencies point one way: dsp-bridge <- drivers <- rig <- reports/cli ----
# hostio (pty, raw tty, TCP) sits below both the emulator and drivers; board code never uses it.
# Each module exports only its own headers (cmake/rig_module.cmake; docs/architecture.md "Layers").
include(cmake/rig_module.cmake)
add_subdirectory(hostio)
add_subdirectory(dsp-bridge)
add_subdirectory(drivers)
add_subdirectory(rig)
add_subdirectory(reports)
add_subdirectory(rig/cli)   # the `rig` executable, last: it links every module

# ---- unity builds (docs/performance.md "Build and CI") ----
# The libraries and the commands compile a few sources at a time as one: their files share the
# instantiations of fmt, JSON, CLI11, Eigen and the standard library, whose code generation was
# most of each file's compile time. scripts/check-unity.py (CTest layers.unity_<target>) fails on
# what would then change meaning: a file-local name defined in two sources, or a namespace-scope
# `using namespace` that would reach the next file.
option(RIG_UNITY "Compile the libraries and commands as unity sources" ON)
set(RIG_UNITY_TARGETS rig rig_analysis rig_core rig_drivers rig_db rig_reports)
if(RIG_UNITY)
  foreach(t ${RIG_UNITY_TARGETS})
    set_target_properties(${t} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 6)
  endforeach()
endif()
if(RIG_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(RIG_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# ---- build time (docs/performance.md "Build and CI") ----
# The heavy third-party headers are parsed once per target, not once per file: CLI11, JSON, fmt
# and Eigen take most of a command's or a phase's compile time (RIG_PCH, above; tests/CMakeLists.txt
# does the same for the test executables).
if(RIG_PCH)
  target_precompile_headers(rig PRIVATE <CLI/CLI.hpp> <nlohmann/json.hpp> <fmt/format.h> <filesystem> <string>
                            <vector>)
  target_precompile_headers(rig_core PRIVATE <nlohmann/json.hpp> <fmt/format.h> <Eigen/Core> <filesystem> <string>
                            <vector>)
  foreach(lib rig_db rig_reports)
    target_precompile_headers(${lib} PRIVATE <nlohmann/json.hpp> <fmt/format.h> <filesystem> <string> <vector>)
  endforeach()
endif()
