add_executable(config_test
  config_loader_test.cpp
  config_loader_fuzz_test.cpp
  config_loader_rules_test.cpp
  config_window_test.cpp
  key_suggest_test.cpp
  wall_geometry_test.cpp
  wall_geometry_stitch_test.cpp
  wall_geometry_kooima_test.cpp
)
target_link_libraries(config_test PRIVATE wallsync_config GTest::gtest_main)
target_compile_definitions(config_test PRIVATE
  WALLSYNC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(config_test)
