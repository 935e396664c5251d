# The node library: the TileRenderer implementations and (later) the
# networked frame loop.
set(NODE_SOURCES
  gl_tile_renderer.cpp
)
# Networked frame loop (client, node process, precise waiting, null renderer).
set(NODE_LOOP_SOURCES
  client.cpp
  keep_cpus_awake.cpp
  node_process.cpp
  null_tile_renderer.cpp
  precise_wait.cpp
  system_clock.cpp
)
add_library(wallsync_node ${NODE_SOURCES} ${NODE_LOOP_SOURCES})
target_include_directories(wallsync_node PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(wallsync_node PUBLIC wallsync_config wallsync_render PRIVATE spdlog::spdlog)
# The frame loop: the sync/ cores, standalone Asio (header-only).
find_path(ASIO_INCLUDE_DIR asio.hpp REQUIRED)
target_include_directories(wallsync_node SYSTEM PUBLIC ${ASIO_INCLUDE_DIR})
target_compile_definitions(wallsync_node PUBLIC ASIO_STANDALONE ASIO_NO_DEPRECATED)
target_link_libraries(wallsync_node PUBLIC wallsync_sync Threads::Threads)

# The `wallsync-node` executable: one file per subcommand (commands.h).
set(NODE_CLI_SOURCES
  main.cpp
  cmd_check.cpp
  cmd_render.cpp
  cmd_run.cpp
  cmd_stitch.cpp
)
add_executable(wallsync-node ${NODE_CLI_SOURCES})
target_include_directories(wallsync-node PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(wallsync-node PRIVATE wallsync_node wallsync_config wallsync_render CLI11::CLI11
                                            spdlog::spdlog)
