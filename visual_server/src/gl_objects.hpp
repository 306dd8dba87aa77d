#pragma once
// GL objects as move-only RAII handles (after Magnum): the destructor deletes, nothing is
// deleted by hand. Needs the owning context current when created and destroyed.

#include <utility>

#include <epoxy/gl.h>

namespace roadlux::visual_server::gl {

enum class Kind { kBuffer, kTexture, kFramebuffer, kVertexArray, kProgram, kShader, kQuery, kSampler };

void destroy(Kind kind, GLuint id);

template <Kind K>
class Handle {
 public:
  Handle() = default;
  explicit Handle(GLuint id) : id_(id) {}
  ~Handle() { reset(); }
  Handle(Handle&& o) noexcept : id_(std::exchange(o.id_, 0)) {}
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, 0);
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;

  GLuint id() const { return id_; }
  explicit operator bool() const { return id_ != 0; }
  void reset() {
    if (id_) destroy(K, id_);
    id_ = 0;
  }

 private:
  GLuint id_ = 0;
};

using Buffer = Handle<Kind::kBuffer>;
using Texture = Handle<Kind::kTexture>;
using Framebuffer = Handle<Kind::kFramebuffer>;
using VertexArray = Handle<Kind::kVertexArray>;
using Program = Handle<Kind::kProgram>;
using Shader = Handle<Kind::kShader>;
using Query = Handle<Kind::kQuery>;
using Sampler = Handle<Kind::kSampler>;

Buffer make_buffer(GLsizeiptr bytes, const void* data, GLbitfield flags);
Texture make_texture_2d(GLenum internal_format, int width, int height);
Framebuffer make_framebuffer();
VertexArray make_vertex_array();
Query make_query(GLenum target);

}  // namespace roadlux::visual_server::gl
