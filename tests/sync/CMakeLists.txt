set(SYNC_CLOCK_TESTS
  clock_sync_test.cpp
  genlock_servo_test.cpp
  sim/genlock_harness_test.cpp
  retrace_clock_test.cpp
  sim_clock_test.cpp
)
set(SYNC_WIRE_TESTS
  frame_record_test.cpp
  percentiles_test.cpp
  protocol_test.cpp
)
set(SYNC_CORE_TESTS
  frame_rows_test.cpp
  master_core_end_test.cpp
  master_core_records_test.cpp
  master_core_test.cpp
  node_core_test.cpp
  sim_faults_test.cpp
  sim_simulator_test.cpp
  swap_barrier_test.cpp
)
add_executable(sync_test ${SYNC_CLOCK_TESTS} ${SYNC_WIRE_TESTS} ${SYNC_CORE_TESTS})
target_link_libraries(sync_test PRIVATE wallsync_sync GTest::gmock GTest::gtest_main)
gtest_discover_tests(sync_test)
# Core & simulator: the simulate command's reports are byte-identical for a seed.
if(TARGET wallsync)
  add_test(NAME SimulateCommand.SameSeedWritesByteIdenticalReports
           COMMAND ${CMAKE_COMMAND} -DWALLSYNC=$<TARGET_FILE:wallsync>
                   -DCONFIG=${PROJECT_SOURCE_DIR}/config/examples/local-2x2.toml
                   -DOUT=${CMAKE_CURRENT_BINARY_DIR}/simulate_cli
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/sim_cli_determinism.cmake)
endif()
