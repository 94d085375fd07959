# Lab integration: boards exported through Debian's real ser2net (raw and telnet RFC 2217), and
# the labgrid example (lab/labgrid/) run with Debian's labgrid. The tests start and stop ser2net
# and the emulator themselves; they need the rig and vc33-emu binaries.
if(NOT TARGET rig OR NOT TARGET vc33-emu)
  return()
endif()

add_executable(lab_test_ser2net test_ser2net.cpp)
target_link_libraries(lab_test_ser2net PRIVATE rig_warnings rig::drivers GTest::gtest_main fmt::fmt
  nlohmann_json::nlohmann_json)
if(TARGET dsp_c3x)
  target_link_libraries(lab_test_ser2net PRIVATE dsp_c3x)
endif()
target_compile_definitions(lab_test_ser2net PRIVATE RIG_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  RIG_BINARY="$<TARGET_FILE:rig>" RIG_EMULATOR="$<TARGET_FILE:vc33-emu>")
add_dependencies(lab_test_ser2net rig vc33-emu)
# COST 50: the longest tests (the link-fault run through ser2net takes ~45 s) start first; a fresh
# build has no CTest timing data to order by.
gtest_discover_tests(lab_test_ser2net DISCOVERY_TIMEOUT 60 PROPERTIES LABELS lab COST 50)

# lab_export: a live export for scripts (the labgrid example's driver).
add_executable(lab_export lab_export.cpp)
target_link_libraries(lab_export PRIVATE rig_warnings)
add_dependencies(lab_export vc33-emu)

# The labgrid example (lab/labgrid/) with Debian's labgrid and pytest, which live in Debian's
# python (not a pyenv one first on PATH). Skipped (exit 77) only where labgrid is not installed.
set(RIG_LAB_PYTHON /usr/bin/python3 CACHE FILEPATH "Python with labgrid and pytest (Debian's)")
if(EXISTS ${RIG_LAB_PYTHON})
  add_test(NAME lab.labgrid_example
    COMMAND ${RIG_LAB_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/run_labgrid_example.py
      --lab-export $<TARGET_FILE:lab_export> --emulator $<TARGET_FILE:vc33-emu> --rig $<TARGET_FILE:rig>
      --example ${CMAKE_SOURCE_DIR}/lab/labgrid)
else()
  add_test(NAME lab.labgrid_example
    COMMAND sh -c "echo 'SKIPPED: no ${RIG_LAB_PYTHON} (Debian python3 with labgrid: scripts/setup.sh)'; exit 77")
endif()
set_tests_properties(lab.labgrid_example PROPERTIES SKIP_RETURN_CODE 77 LABELS lab TIMEOUT 300)

# `rig run --format lava` through lava-dispatcher's own signal pattern and parsing code, taken
# from Debian's package at test time (downloaded once into build/lava-dispatcher/ of the checkout,
# shared by build/ and build-asan/ so CI fetches it once; never installed or committed). Skipped
# (77) only where the package cannot be had.
if(EXISTS ${RIG_LAB_PYTHON})
  add_test(NAME lab.lava_signals
    COMMAND ${RIG_LAB_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_lava_signals.py
      --rig $<TARGET_FILE:rig> --emulator $<TARGET_FILE:vc33-emu> --cache ${CMAKE_SOURCE_DIR}/build/lava-dispatcher --source ${CMAKE_SOURCE_DIR})
else()
  add_test(NAME lab.lava_signals
    COMMAND sh -c "echo 'SKIPPED: no ${RIG_LAB_PYTHON} (Debian python3)'; exit 77")
endif()
set_tests_properties(lab.lava_signals PROPERTIES SKIP_RETURN_CODE 77 LABELS lab TIMEOUT 120)
