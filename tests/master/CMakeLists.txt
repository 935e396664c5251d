# Runs the built `wallsync` executable as a user would.
add_executable(master_test
  cmd_check_test.cpp
  cmd_report_test.cpp
)
target_link_libraries(master_test PRIVATE GTest::gtest_main)
target_compile_definitions(master_test PRIVATE
  WALLSYNC_EXE="$<TARGET_FILE:wallsync>"
  WALLSYNC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(master_test wallsync)
# `check` has wallsync-node load the scene.
if(TARGET wallsync-node)
  add_dependencies(master_test wallsync-node)
endif()
gtest_discover_tests(master_test)

# Report writers: their own binary, so they build while the rest of master/ is young.
add_executable(report_test report_writer_test.cpp)
target_link_libraries(report_test PRIVATE wallsync_master nlohmann_json::nlohmann_json GTest::gtest_main)
gtest_discover_tests(report_test)
