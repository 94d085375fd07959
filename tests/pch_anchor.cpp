// Anchors tests/CMakeLists.txt rig_test_pch: the target exists to build the tests' precompiled header.
