# Google Benchmark executables (configured only when benchmark is installed).
add_executable(wallsync_bench_render render_bench.cpp)
target_link_libraries(wallsync_bench_render PRIVATE wallsync_render benchmark::benchmark)

# CPU oracles: Warnock visibility per depth limit, shadow-volume geometry, ray-cast shadows.
add_executable(wallsync_bench_cpu warnock_bench.cpp)
target_link_libraries(wallsync_bench_cpu PRIVATE wallsync_render benchmark::benchmark)

# Timing core: simulator throughput and barrier latency versus node count.
add_executable(wallsync_bench_sim sim_bench.cpp)
target_link_libraries(wallsync_bench_sim PRIVATE wallsync_sync benchmark::benchmark)

# Stencil pipeline: per-pass GPU ms, z-pass versus z-fail, volume fill, culling saving.
add_executable(wallsync_bench_stencil stencil_bench.cpp)
target_link_libraries(wallsync_bench_stencil PRIVATE wallsync_render benchmark::benchmark)

# Machine-stall witness for bench/barrier_bench (the integration tests' probe).
add_executable(wallsync_stall_probe stall_probe_main.cpp
               ${PROJECT_SOURCE_DIR}/tests/integration/stall_probe.cpp)
target_include_directories(wallsync_stall_probe PRIVATE ${PROJECT_SOURCE_DIR})
find_package(Threads REQUIRED)
target_link_libraries(wallsync_stall_probe PRIVATE Threads::Threads)

# The floor under a master-based barrier: one sender, N receiver processes, loopback TCP.
# Its "awake" receivers run the node's CPU spinners (node/keep_cpus_awake.h).
add_executable(wallsync_loopback_fanout loopback_fanout.cpp)
target_link_libraries(wallsync_loopback_fanout PRIVATE wallsync_node)
