#include "render/shader_program.h"

#include <utility>
#include <vector>

#include <glm/gtc/type_ptr.hpp>

namespace wallsync::render {
namespace {

std::string info_log(GLuint object, bool is_program) {
  GLint length = 0;
  if (is_program) glGetProgramiv(object, GL_INFO_LOG_LENGTH, &length);
  else glGetShaderiv(object, GL_INFO_LOG_LENGTH, &length);
  std::vector<char> log(static_cast<std::size_t>(length > 1 ? length : 1), '\0');
  if (is_program) glGetProgramInfoLog(object, length, nullptr, log.data());
  else glGetShaderInfoLog(object, length, nullptr, log.data());
  std::string s(log.data());
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  for (char& c : s) if (c == '\n') c = ' ';  // errors are one line
  return s;
}

Result<GLuint> compile(GLenum stage, const std::string& src, const std::string& what) {
  GLuint shader = glCreateShader(stage);
  const char* text = src.c_str();
  glShaderSource(shader, 1, &text, nullptr);
  glCompileShader(shader);
  GLint ok = 0;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (ok == GL_FALSE) {
    std::string log = info_log(shader, false);
    glDeleteShader(shader);
    return make_error(ErrorCode::kUnavailable, what + " shader failed to compile: " + log);
  }
  return shader;
}

}  // namespace

Result<ShaderProgram> ShaderProgram::create(const std::string& name,
                                            const std::string& vertex_src,
                                            const std::string& fragment_src) {
  Result<GLuint> vs = compile(GL_VERTEX_SHADER, vertex_src, name + " vertex");
  if (!vs) return vs.error();
  Result<GLuint> fs = compile(GL_FRAGMENT_SHADER, fragment_src, name + " fragment");
  if (!fs) {
    glDeleteShader(*vs);
    return fs.error();
  }
  ShaderProgram out;
  out.program_ = glCreateProgram();
  glAttachShader(out.program_, *vs);
  glAttachShader(out.program_, *fs);
  glLinkProgram(out.program_);
  glDeleteShader(*vs);
  glDeleteShader(*fs);
  GLint ok = 0;
  glGetProgramiv(out.program_, GL_LINK_STATUS, &ok);
  if (ok == GL_FALSE)
    return make_error(ErrorCode::kUnavailable,
                      name + " program failed to link: " + info_log(out.program_, true));
  return out;
}

ShaderProgram::~ShaderProgram() {
  if (program_ != 0) glDeleteProgram(program_);
}

ShaderProgram::ShaderProgram(ShaderProgram&& other) noexcept
    : program_(std::exchange(other.program_, 0)) {}

ShaderProgram& ShaderProgram::operator=(ShaderProgram&& other) noexcept {
  if (this != &other) {
    if (program_ != 0) glDeleteProgram(program_);
    program_ = std::exchange(other.program_, 0);
  }
  return *this;
}

void ShaderProgram::set(const char* name, const glm::mat4& m) const {
  glUniformMatrix4fv(glGetUniformLocation(program_, name), 1, GL_FALSE, glm::value_ptr(m));
}
void ShaderProgram::set(const char* name, const glm::vec3& v) const {
  glUniform3fv(glGetUniformLocation(program_, name), 1, glm::value_ptr(v));
}
void ShaderProgram::set(const char* name, float v) const {
  glUniform1f(glGetUniformLocation(program_, name), v);
}
void ShaderProgram::set(const char* name, int v) const {
  glUniform1i(glGetUniformLocation(program_, name), v);
}
void ShaderProgram::set(const char* name, unsigned v) const {
  glUniform1ui(glGetUniformLocation(program_, name), v);
}

}  // namespace wallsync::render
