#include "gl_objects.hpp"

namespace roadlux::visual_server::gl {

void destroy(Kind kind, GLuint id) {
  switch (kind) {
    case Kind::kBuffer: glDeleteBuffers(1, &id); break;
    case Kind::kTexture: glDeleteTextures(1, &id); break;
    case Kind::kFramebuffer: glDeleteFramebuffers(1, &id); break;
    case Kind::kVertexArray: glDeleteVertexArrays(1, &id); break;
    case Kind::kProgram: glDeleteProgram(id); break;
    case Kind::kShader: glDeleteShader(id); break;
    case Kind::kQuery: glDeleteQueries(1, &id); break;
    case Kind::kSampler: glDeleteSamplers(1, &id); break;
  }
}

Buffer make_buffer(GLsizeiptr bytes, const void* data, GLbitfield flags) {
  GLuint id = 0;
  glCreateBuffers(1, &id);
  glNamedBufferStorage(id, bytes, data, flags);
  return Buffer(id);
}

Texture make_texture_2d(GLenum internal_format, int width, int height) {
  GLuint id = 0;
  glCreateTextures(GL_TEXTURE_2D, 1, &id);
  glTextureStorage2D(id, 1, internal_format, width, height);
  return Texture(id);
}

Framebuffer make_framebuffer() {
  GLuint id = 0;
  glCreateFramebuffers(1, &id);
  return Framebuffer(id);
}

VertexArray make_vertex_array() {
  GLuint id = 0;
  glCreateVertexArrays(1, &id);
  return VertexArray(id);
}

Query make_query(GLenum target) {
  GLuint id = 0;
  glCreateQueries(target, 1, &id);
  return Query(id);
}

}  // namespace roadlux::visual_server::gl
