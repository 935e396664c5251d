add_library(wallsync_config
  config_loader.cpp
  key_suggest.cpp
  section_readers.cpp
  section_readers_space.cpp
  text_check.cpp
  toml_reader.cpp
  wall_geometry.cpp
)
target_include_directories(wallsync_config PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(wallsync_config PUBLIC glm::glm PRIVATE tomlplusplus::tomlplusplus)
