# Report writers: their own binary, so they build while the rest of master/ is young.
add_executable(report_test report_writer_test.cpp)
target_link_libraries(report_test PRIVATE wallsync_master nlohmann_json::nlohmann_json GTest::gtest_main)
gtest_discover_tests(report_test)
