#include "../uniform_blocks.hpp"
#include "passes.hpp"

namespace roadlux::visual_server {

PhongMaterial::PhongMaterial() {
  spec_ = {{"surface.vert"}, {"lamps.glsl", "phong.glsl", "fog.glsl", "surface.frag"}};
  ubo_ = gl::make_buffer(sizeof(std140::PhongBlock), nullptr, GL_DYNAMIC_STORAGE_BIT);
}

void PhongMaterial::set_scene(const scenarios::SceneDescription& scene) {
  std140::PhongBlock b{};
  for (int m = 0; m < scenarios::kMaterialCount; ++m) {
    const scenarios::SurfaceMaterial& mat = scene.materials[static_cast<size_t>(m)];
    b.phong_materials[2 * m] = {{mat.albedo[0], mat.albedo[1], mat.albedo[2], mat.specular}};
    b.phong_materials[2 * m + 1] = {{mat.shininess, 0.0f, 0.0f, 0.0f}};
  }
  glNamedBufferSubData(ubo_.id(), 0, sizeof b, &b);
}

void PhongMaterial::bind() const { glBindBufferBase(GL_UNIFORM_BUFFER, std140::PhongBlock::kBinding, ubo_.id()); }

}  // namespace roadlux::visual_server
