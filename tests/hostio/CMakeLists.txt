# hostio: pty, raw tty and TCP helpers over real ptys and loopback sockets.
add_executable(hostio_tests test_hostio.cpp)
target_link_libraries(hostio_tests PRIVATE hostio rig_warnings GTest::gtest_main)
gtest_discover_tests(hostio_tests DISCOVERY_TIMEOUT 60)
