# test_svg: the SVG writer (ticks, tick formats, log and date axes, escaping, decimation).
# reports_fixture: the stored runs the report tests render (tests/reports/fixture.hpp), built once
# per ctest run as a CTest fixture. test_report: reports of those runs, checked as a person sees
# them (headless Chromium: one browser launch measures every text box of every plot; PDF through
# poppler) and through the real `rig report` command.
add_executable(reports_test_svg test_svg.cpp)
target_link_libraries(reports_test_svg PRIVATE rig_warnings rig::reports GTest::gtest_main)
gtest_discover_tests(reports_test_svg DISCOVERY_TIMEOUT 60)

set(RIG_REPORTS_FIXTURE_DIR ${CMAKE_BINARY_DIR}/reports-fixture)
add_executable(reports_fixture report_fixture.cpp)
target_link_libraries(reports_fixture PRIVATE rig_warnings rig_db rig::analysis dsp::filter_host dsp_c3x fmt::fmt
  nlohmann_json::nlohmann_json SQLite::SQLite3)
target_compile_definitions(reports_fixture PRIVATE RIG_EXE="$<TARGET_FILE:rig>" RIG_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  RIG_REPORTS_FIXTURE_DIR="${RIG_REPORTS_FIXTURE_DIR}")
add_dependencies(reports_fixture rig vc33-emu)
add_test(NAME reports_fixture COMMAND reports_fixture)
set_tests_properties(reports_fixture PROPERTIES FIXTURES_SETUP reports_runs TIMEOUT 120)

add_executable(reports_test_report test_report.cpp)
target_link_libraries(reports_test_report PRIVATE rig_warnings rig::reports rig_db fmt::fmt SQLite::SQLite3
  GTest::gtest_main)
target_compile_definitions(reports_test_report PRIVATE RIG_EXE="$<TARGET_FILE:rig>"
  RIG_FIXTURE_EXE="$<TARGET_FILE:reports_fixture>" RIG_REPORTS_FIXTURE_DIR="${RIG_REPORTS_FIXTURE_DIR}")
add_dependencies(reports_test_report rig reports_fixture)
gtest_discover_tests(reports_test_report DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 120 FIXTURES_REQUIRED reports_runs)
