# One test executable per test_*.cpp (filter core: reference, precision, paper figures, config,
# fast runs, dynamic response, the board's native build).
rig_numeric_code()  # cmake/rig_module.cmake: -O1 in the Sanitize build
file(GLOB RIG_FILTER_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${RIG_FILTER_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(filter_${name} ${src})
  target_link_libraries(filter_${name} PRIVATE rig_warnings dsp_filter_host dsp_filter dsp_c3x
    Eigen3::Eigen GTest::gtest_main)
  gtest_discover_tests(filter_${name} DISCOVERY_TIMEOUT 60)
endforeach()
# test_kf_response runs tests/filter/kf_response_scipy.py (scipy.signal) where /usr/bin/python3 has it.
target_compile_definitions(filter_test_kf_response PRIVATE RIG_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# test_kf_native also runs the board's firmware table fw_kf_ops_nat (dsp_firmware_kf).
target_link_libraries(filter_test_kf_native PRIVATE dsp_firmware_kf)
