// Anchor of the tests' shared precompiled header (tests/CMakeLists.txt, csc_test_pch, an executable
// whose main is GoogleTest's): the header is built with this target and reused by every test.
