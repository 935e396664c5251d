// GLSL program objects: compile and link with errors as values.
//
// Sources are written for GLSL 3.30 core so that the 3.3 fallback context
// runs them too. A compile or link failure returns an Error carrying the
// driver's log and the stage name.
// Requires: a current GL context. Thread safety: none.
#pragma once

#include <string>

#include <epoxy/gl.h>
#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "config/result.h"

namespace wallsync::render {

class ShaderProgram {
 public:
  static Result<ShaderProgram> create(const std::string& name, const std::string& vertex_src,
                                      const std::string& fragment_src);
  ShaderProgram() = default;
  ~ShaderProgram();
  ShaderProgram(ShaderProgram&& other) noexcept;
  ShaderProgram& operator=(ShaderProgram&& other) noexcept;
  ShaderProgram(const ShaderProgram&) = delete;
  ShaderProgram& operator=(const ShaderProgram&) = delete;

  GLuint id() const { return program_; }
  void use() const { glUseProgram(program_); }
  // Uniform setters; a name the linker optimised away is silently ignored.
  void set(const char* name, const glm::mat4& m) const;
  void set(const char* name, const glm::vec3& v) const;
  void set(const char* name, float v) const;
  void set(const char* name, int v) const;
  void set(const char* name, unsigned v) const;

 private:
  GLuint program_ = 0;
};

}  // namespace wallsync::render
