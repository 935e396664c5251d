# Clocks, retrace, clock sync, genlock.
set(SYNC_CLOCK_SOURCES
  clock_sync.cpp
  genlock_servo.cpp
  retrace_clock.cpp
  sim_clock.cpp
  sim/genlock_harness.cpp
)
# Wire protocol, the join MAC, frame statistics.
set(SYNC_WIRE_SOURCES
  frame_record.cpp
  join_mac.cpp
  percentiles.cpp
  protocol.cpp
)
# Master/node frame state machines and the deterministic simulator (sim/).
set(SYNC_CORE_SOURCES
  frame_rows.cpp
  house_sync.cpp
  master_core.cpp
  master_free_run.cpp
  node_core.cpp
  sim/scale_config.cpp
  sim/simulator.cpp
  swap_barrier.cpp
)
add_library(wallsync_sync ${SYNC_CLOCK_SOURCES} ${SYNC_WIRE_SOURCES} ${SYNC_CORE_SOURCES})
target_include_directories(wallsync_sync PUBLIC ${PROJECT_SOURCE_DIR})
# libsodium: the join handshake's HMAC and nonces (join_mac.cpp).
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
target_link_libraries(wallsync_sync PUBLIC wallsync_config PkgConfig::SODIUM)
