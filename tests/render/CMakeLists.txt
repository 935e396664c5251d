set(RENDER_GL_TESTS
)
set(RENDER_CPU_TESTS
)
add_executable(render_test ${RENDER_GL_TESTS} ${RENDER_CPU_TESTS})
target_link_libraries(render_test PRIVATE wallsync_render GTest::gtest_main)
target_compile_definitions(render_test PRIVATE WALLSYNC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Suites whose names start with "Gl" need a GL context (llvmpipe): label them gl.
gtest_discover_tests(render_test TEST_FILTER "Gl*" PROPERTIES LABELS gl)
gtest_discover_tests(render_test TEST_FILTER "-Gl*")
