# GL renderer adapter and the wallsync-node offline commands (need llvmpipe: suites Gl*).
set(NODE_GL_TESTS
  gl_tile_renderer_test.cpp
  cmd_render_test.cpp
)
# Frame loop, client, precise waiting.
set(NODE_TESTS
  client_test.cpp
  cmd_run_test.cpp
  keep_cpus_awake_test.cpp
  node_process_test.cpp
  null_tile_renderer_test.cpp
  precise_wait_test.cpp
  scripted_master.cpp
)
add_executable(node_test ${NODE_GL_TESTS} ${NODE_TESTS})
target_link_libraries(node_test PRIVATE wallsync_node GTest::gtest_main)
target_compile_definitions(node_test PRIVATE WALLSYNC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             WALLSYNC_NODE_EXE="$<TARGET_FILE:wallsync-node>")
add_dependencies(node_test wallsync-node)
gtest_discover_tests(node_test TEST_FILTER "Gl*" PROPERTIES LABELS gl)
gtest_discover_tests(node_test TEST_FILTER "-Gl*")
