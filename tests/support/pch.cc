// The unit that compiles the tests' precompiled header (tests/CMakeLists.txt, mpog_test_pch).
