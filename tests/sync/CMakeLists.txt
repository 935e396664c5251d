set(SYNC_CLOCK_TESTS
)
set(SYNC_WIRE_TESTS
  frame_record_test.cpp
  percentiles_test.cpp
  protocol_test.cpp
)
set(SYNC_CORE_TESTS
)
add_executable(sync_test ${SYNC_CLOCK_TESTS} ${SYNC_WIRE_TESTS} ${SYNC_CORE_TESTS})
target_link_libraries(sync_test PRIVATE wallsync_sync GTest::gmock GTest::gtest_main)
gtest_discover_tests(sync_test)
