# The master library: report writing, and (later) the TCP server and launcher.
set(MASTER_SOURCES
  capture.cpp
  handshake.cpp
  launcher.cpp
  master_process.cpp
  progress.cpp
  report_writer.cpp
  server.cpp
)
# The `wallsync` executable: one file per subcommand.
set(MASTER_CLI_SOURCES
  cmd_simulate.cpp
  cmd_check.cpp
  cmd_launch.cpp
  cmd_master.cpp
  cmd_report.cpp
  main.cpp
  run_command.cpp
)
if(MASTER_SOURCES)
  add_library(wallsync_master ${MASTER_SOURCES})
  target_include_directories(wallsync_master PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(wallsync_master PUBLIC wallsync_config)
  target_link_libraries(wallsync_master PUBLIC nlohmann_json::nlohmann_json)  # report_writer
endif()
add_executable(wallsync ${MASTER_CLI_SOURCES})
set_source_files_properties(cmd_report.cpp PROPERTIES COMPILE_DEFINITIONS WALLSYNC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(wallsync PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(wallsync PRIVATE wallsync_config CLI11::CLI11)
if(TARGET wallsync_master)
  target_link_libraries(wallsync PRIVATE wallsync_master)
endif()

# Processes over TCP: standalone Asio (header-only).
find_path(ASIO_INCLUDE_DIR asio.hpp REQUIRED)
if(TARGET wallsync_master)
  target_include_directories(wallsync_master SYSTEM PUBLIC ${ASIO_INCLUDE_DIR})
  target_compile_definitions(wallsync_master PUBLIC ASIO_STANDALONE ASIO_NO_DEPRECATED)
  target_link_libraries(wallsync_master PUBLIC wallsync_sync Threads::Threads)
endif()
