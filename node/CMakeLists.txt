# The node library: the TileRenderer implementations and (later) the
# networked frame loop.
set(NODE_SOURCES
  gl_tile_renderer.cpp
)
# Networked frame loop (client, node process, precise waiting, null renderer).
set(NODE_LOOP_SOURCES
)
add_library(wallsync_node ${NODE_SOURCES} ${NODE_LOOP_SOURCES})
target_include_directories(wallsync_node PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(wallsync_node PUBLIC wallsync_config wallsync_render PRIVATE spdlog::spdlog)

# The `wallsync-node` executable: one file per subcommand (commands.h).
set(NODE_CLI_SOURCES
  main.cpp
  cmd_render.cpp
  cmd_stitch.cpp
)
add_executable(wallsync-node ${NODE_CLI_SOURCES})
target_include_directories(wallsync-node PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(wallsync-node PRIVATE wallsync_node wallsync_config wallsync_render CLI11::CLI11
                                            spdlog::spdlog)
