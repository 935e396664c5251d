# Multi-process tests: real `wallsync` and `wallsync-node` processes on 127.0.0.1.
# Each test uses a loopback port that was free when it started (free_port()) and a
# temporary output folder.
set(INTEGRATION_TESTS
  cluster_harness.cpp
  raw_client.cpp
  report_reader.cpp
  stall_probe.cpp
  join_test.cpp
  server_test.cpp
  server_rejoin_test.cpp
  master_units_test.cpp
)
# Tests that need wallsync-node (added once node/ builds it).
set(INTEGRATION_NODE_TESTS
  cluster_test.cpp
  failure_test.cpp
  rejoin_test.cpp
  gl_launch_test.cpp
  priority_test.cpp
)
# The node's own integration tests (node_*_test.cpp).
set(INTEGRATION_NODE_OWN_TESTS
  node_connect_test.cpp
  node_master_gone_test.cpp
)
if(TARGET wallsync-node)
  list(APPEND INTEGRATION_TESTS ${INTEGRATION_NODE_TESTS} ${INTEGRATION_NODE_OWN_TESTS})
  set(WALLSYNC_NODE_PATH $<TARGET_FILE:wallsync-node>)
else()
  set(WALLSYNC_NODE_PATH "")
endif()
add_executable(integration_test ${INTEGRATION_TESTS})
target_link_libraries(integration_test PRIVATE wallsync_master nlohmann_json::nlohmann_json
                      GTest::gtest_main)
target_compile_definitions(integration_test PRIVATE
  WALLSYNC_EXE="$<TARGET_FILE:wallsync>"
  WALLSYNC_NODE_EXE="${WALLSYNC_NODE_PATH}"
  WALLSYNC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(integration_test wallsync)
if(TARGET wallsync-node)
  add_dependencies(integration_test wallsync-node)
endif()
# Run alone: these measure real process timing, which a parallel GL test on a
# 2-core machine would disturb.
gtest_discover_tests(integration_test PROPERTIES LABELS integration TIMEOUT 180 RUN_SERIAL TRUE)
