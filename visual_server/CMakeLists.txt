# roadlux::visual_server — GL context, scene, renderer, server loop; and the roadlux executable.
add_library(roadlux_visual_server
  src/gl_context_egl.cpp
  src/gl_context_glfw.cpp
  src/scene.cpp
  src/sun.cpp
  src/renderer.cpp
  src/image_io.cpp
  src/server.cpp
  src/in_process_server.cpp)
add_library(roadlux::visual_server ALIAS roadlux_visual_server)
roadlux_embed_shaders(TARGET roadlux_visual_server NAMESPACE roadlux::visual_server FILES
  shaders/frame_uniforms.glsl
  shaders/surface.vert
  shaders/surface.frag
  shaders/fullscreen.vert
  shaders/sky.frag
  shaders/tonemap.frag)
target_include_directories(roadlux_visual_server PUBLIC include)
target_compile_definitions(roadlux_visual_server PRIVATE ROADLUX_VERSION="${PROJECT_VERSION}")
target_link_libraries(roadlux_visual_server
  PUBLIC roadlux::protocol roadlux::btf roadlux::headlamps glm::glm
  PRIVATE roadlux::warnings roadlux::sanitizers PkgConfig::EPOXY PkgConfig::EGL glfw
          PkgConfig::OIIO PkgConfig::GEOGRAPHICLIB fmt::fmt nlohmann_json::nlohmann_json Threads::Threads)

add_library(roadlux_visual_server_cli cli/serve_command.cpp cli/demo_command.cpp cli/bench_command.cpp)
add_library(roadlux::visual_server_cli ALIAS roadlux_visual_server_cli)
target_include_directories(roadlux_visual_server_cli PUBLIC cli/include)
target_link_libraries(roadlux_visual_server_cli PUBLIC roadlux::visual_server CLI11::CLI11
  PRIVATE roadlux::scenarios roadlux::btf roadlux::warnings roadlux::sanitizers fmt::fmt nlohmann_json::nlohmann_json
          Eigen3::Eigen)

add_executable(roadlux cli/main.cpp)
target_compile_definitions(roadlux PRIVATE ROADLUX_VERSION="${PROJECT_VERSION}")
target_link_libraries(roadlux PRIVATE roadlux::visual_server_cli roadlux::protocol_cli roadlux::headlamps_cli roadlux::btf_cli roadlux::warnings
  roadlux::sanitizers)
