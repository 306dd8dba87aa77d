#pragma once
// Programs compiled lazily, once per (shader files, variant), with their compile time. A
// vertex shader reads no variant bits, so it is compiled once and shared by every variant.

#include <map>
#include <string>
#include <tuple>
#include <vector>

#include "gl_objects.hpp"
#include "roadlux/support/error.hpp"
#include "roadlux/visual_server/variant.hpp"

namespace roadlux::visual_server {

// A stage's source: files (embedded at build time) concatenated after the common preamble
// (#version, variant #defines, uniform blocks, common.glsl).
struct ShaderSpec {
  std::vector<std::string> vertex, fragment;
};

struct CompiledProgram {
  std::string name;  // "surface.vert+phong.glsl+surface.frag"
  Variant variant;
  double compile_ms = 0;  // CPU time of compile + link (the driver compiles synchronously here)
};

class ProgramCache {
 public:
  // The program for `spec` under `variant`, compiled now if it is new. The error names the
  // variant and the file that failed, with the driver's log.
  Result<GLuint> get(const ShaderSpec& spec, Variant variant);
  const std::vector<CompiledProgram>& compiled() const { return compiled_; }

 private:
  Result<GLuint> shader(GLenum stage, const std::vector<std::string>& files, Variant variant);
  std::map<std::tuple<std::vector<std::string>, std::vector<std::string>, uint32_t>, gl::Program> programs_;
  std::map<std::tuple<GLenum, std::vector<std::string>, uint32_t>, gl::Shader> shaders_;
  std::vector<CompiledProgram> compiled_;
};

}  // namespace roadlux::visual_server
