set(RENDER_GL_TESTS
  egl_context_test.cpp
  framebuffer_test.cpp
  image_test.cpp
  stitch_test.cpp
  obj_loader_test.cpp
  culling_test.cpp
  pass_graph_test.cpp
  wall_renderer_test.cpp
  stitching_proof_test.cpp
  stereo_test.cpp
  window_context_test.cpp
  test_configs.cpp
  stencil_test_util.cpp
  gl_shadow_volume_test.cpp
  gl_shadow_fallback_test.cpp
  gl_pass_culling_test.cpp
  gl_mirror_test.cpp
  gl_warnock_vs_gl_test.cpp
  gl_shadow_stitching_test.cpp
  gl_fence_test.cpp
)
set(RENDER_CPU_TESTS
  mesh_topology_test.cpp
  polygon_triangulation_test.cpp
  convex_separation_test.cpp
  shadow_volume_geometry_test.cpp
  cpu_raster_test.cpp
  warnock_test.cpp
  raycast_shadows_test.cpp
  fence_test.cpp
  builtin_scene_test.cpp
  obj_materials_test.cpp
  test_temp_dir_test.cpp
)
add_executable(render_test ${RENDER_GL_TESTS} ${RENDER_CPU_TESTS})
target_link_libraries(render_test PRIVATE wallsync_render GTest::gtest_main)
target_compile_definitions(render_test PRIVATE WALLSYNC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Suites whose names start with "Gl" need a GL context (llvmpipe): label them gl.
# GlWindow* needs an X display: it runs below under xvfb-run instead.
gtest_discover_tests(render_test TEST_FILTER "Gl*-GlWindow*" PROPERTIES LABELS gl)
gtest_discover_tests(render_test TEST_FILTER "-Gl*")
# -noreset: by default Xvfb resets when its last client disconnects, and a test
# that opens a new GLFW context during that reset fails to open the display.
add_test(NAME render_test.GlWindow
  COMMAND xvfb-run -a -s "-screen 0 1280x1024x24 -noreset" $<TARGET_FILE:render_test>
          --gtest_filter=GlWindow*)
set_tests_properties(render_test.GlWindow PROPERTIES LABELS gl)
