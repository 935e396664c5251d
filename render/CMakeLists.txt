# Contexts, framebuffers, scene, shading, PNG, stitching (GL side).
set(RENDER_GL_SOURCES
  egl_context.cpp
  window_context.cpp
  framebuffer.cpp
  shader_program.cpp
  image.cpp
  stitch.cpp
  primitives.cpp
  scene.cpp
  builtin_scene.cpp
  obj_loader.cpp
  obj_materials.cpp
  obj_text_check.cpp
  culling.cpp
  view_setup.cpp
  gpu_timer.cpp
  scene_gpu.cpp
  shading_pass.cpp
  pass_graph.cpp
  wall_renderer.cpp
  lit_pass.cpp
  shadow_volume_pass.cpp
  shadow_map_pass.cpp
  mirror_pass.cpp
  stencil_pipeline.cpp
)
# Mesh topology, shadow-volume geometry, CPU oracles (Warnock, ray-cast shadows).
set(RENDER_CPU_SOURCES
  mesh_topology.cpp
  polygon_triangulation.cpp
  convex_separation.cpp
  shadow_volume_geometry.cpp
  cpu_raster.cpp
  warnock.cpp
  raycast_shadows.cpp
)
add_library(wallsync_render ${RENDER_GL_SOURCES} ${RENDER_CPU_SOURCES})
target_include_directories(wallsync_render PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(wallsync_render PUBLIC wallsync_config glm::glm)
# GL side: epoxy loads GL entry points for EGL and GLFW contexts alike.
pkg_check_modules(EPOXY REQUIRED IMPORTED_TARGET epoxy)
find_package(OpenGL REQUIRED COMPONENTS EGL OpenGL)
find_package(glfw3 REQUIRED)
find_package(tinyobjloader REQUIRED)
find_path(STB_INCLUDE_DIR stb/stb_image_write.h REQUIRED)
target_include_directories(wallsync_render SYSTEM PRIVATE ${STB_INCLUDE_DIR})
target_link_libraries(wallsync_render
  PUBLIC PkgConfig::EPOXY OpenGL::EGL
  PRIVATE glfw tinyobjloader::tinyobjloader spdlog::spdlog)
