# Google Benchmark executables (configured only when benchmark is installed).

# CPU oracles: Warnock visibility per depth limit, shadow-volume geometry, ray-cast shadows.
add_executable(wallsync_bench_cpu warnock_bench.cpp)
target_link_libraries(wallsync_bench_cpu PRIVATE wallsync_render benchmark::benchmark)
