# C3x float model tests: one executable per test_*.cpp. The model's tests also run against
# dsp_c3x_portable (the 32-bit-only code path the TI compiler takes); test_c3x_cli.cpp runs the
# built `rig`.
rig_numeric_code()  # cmake/rig_module.cmake: -O1 in the Sanitize build
file(GLOB RIG_C3X_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${RIG_C3X_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(c3x_${name} ${src})
  target_link_libraries(c3x_${name} PRIVATE rig_warnings dsp::c3x GTest::gtest_main)
  gtest_discover_tests(c3x_${name} DISCOVERY_TIMEOUT 60)
  if(NOT name STREQUAL "test_c3x_cli" AND TARGET dsp_c3x_portable)
    add_executable(c3x_${name}_portable ${src})
    target_link_libraries(c3x_${name}_portable PRIVATE rig_warnings dsp_c3x_portable GTest::gtest_main)
    gtest_discover_tests(c3x_${name}_portable DISCOVERY_TIMEOUT 60 TEST_SUFFIX .portable)
  endif()
endforeach()
if(TARGET c3x_test_c3x_cli AND TARGET rig)
  target_compile_definitions(c3x_test_c3x_cli PRIVATE RIG_BINARY="$<TARGET_FILE:rig>")
  add_dependencies(c3x_test_c3x_cli rig)
endif()
