# Contexts, framebuffers, scene, shading, PNG, stitching (GL side).
set(RENDER_GL_SOURCES
)
# Mesh topology, shadow-volume geometry, CPU oracles (Warnock, ray-cast shadows).
set(RENDER_CPU_SOURCES
)
add_library(wallsync_render ${RENDER_GL_SOURCES} ${RENDER_CPU_SOURCES})
target_include_directories(wallsync_render PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(wallsync_render PUBLIC wallsync_config glm::glm)
