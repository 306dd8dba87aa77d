# roadlux::visual_server — GL context, frame inputs, variants, render passes, server loop; and
# the roadlux executable.
add_library(roadlux_visual_server
  src/gl_context_egl.cpp
  src/gl_context_glfw.cpp
  src/gl_objects.cpp
  src/sun.cpp
  src/variant.cpp
  src/frame_inputs.cpp
  src/vehicle_lamps.cpp
  src/control_relay.cpp
  src/airlight.cpp
  src/lamp_tiles.cpp
  src/rendered_assessment.cpp
  src/uniform_blocks.cpp
  src/program_cache.cpp
  src/pass_timer.cpp
  src/passes/hdr_target.cpp
  src/passes/phong_material.cpp
  src/passes/btf_material.cpp
  src/btf_surface.cpp
  src/passes/road_pass.cpp
  src/passes/lamp_lights.cpp
  src/passes/fullscreen_passes.cpp
  src/renderer.cpp
  src/image_io.cpp
  src/frame_capture.cpp
  src/state_inbox.cpp
  src/server.cpp
  src/in_process_server.cpp)
add_library(roadlux::visual_server ALIAS roadlux_visual_server)
roadlux_embed_shaders(TARGET roadlux_visual_server NAMESPACE roadlux::visual_server FILES
  shaders/common.glsl
  shaders/lamps.glsl
  shaders/phong.glsl
  shaders/btf.glsl
  shaders/surface_btf.vert
  shaders/surface_btf.frag
  shaders/btf_factor.frag
  shaders/btf_factor_lamp.glsl
  shaders/btf_factor_outline.glsl
  shaders/btf_factor_pair.glsl
  shaders/btf_factor_sun.glsl
  shaders/surface.vert
  shaders/surface.frag
  shaders/fullscreen.vert
  shaders/sky.frag
  shaders/ground.frag
  shaders/clip_above_horizon.glsl
  shaders/clip_below_horizon.glsl
  shaders/fog.glsl
  shaders/glare.glsl
  shaders/glare.frag
  shaders/glare_near.vert
  shaders/glare_near.frag
  shaders/late_add.glsl
  shaders/late_add.frag
  shaders/ndc_remap.glsl
  shaders/glare_visibility.frag
  shaders/airlight_march.frag
  shaders/tonemap.frag
  shaders/flat.frag
  shaders/fullscreen_shading.frag)
target_include_directories(roadlux_visual_server PUBLIC include)
target_compile_definitions(roadlux_visual_server PRIVATE ROADLUX_VERSION="${PROJECT_VERSION}")
# uniform_blocks.def is included by uniform_blocks.{hpp,cpp}; a change recompiles them.
set_source_files_properties(src/uniform_blocks.cpp src/renderer.cpp src/passes/phong_material.cpp src/passes/road_pass.cpp
  src/passes/btf_material.cpp src/passes/lamp_lights.cpp src/passes/fullscreen_passes.cpp
  PROPERTIES OBJECT_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/uniform_blocks.def)
target_link_libraries(roadlux_visual_server
  PUBLIC roadlux::protocol roadlux::scenarios roadlux::headlamps roadlux::btf roadlux::support glm::glm
  PRIVATE roadlux::warnings roadlux::sanitizers PkgConfig::EPOXY PkgConfig::EGL glfw
          PkgConfig::OIIO fmt::fmt nlohmann_json::nlohmann_json Threads::Threads TBB::tbb)

# `roadlux serve|demo` and `roadlux bench latency|frame`
add_library(roadlux_visual_server_cli cli/serve_command.cpp cli/demo_command.cpp cli/bench_command.cpp cli/btf_render_bench.cpp)
add_library(roadlux::visual_server_cli ALIAS roadlux_visual_server_cli)
target_include_directories(roadlux_visual_server_cli PUBLIC cli/include)
target_link_libraries(roadlux_visual_server_cli PUBLIC roadlux::visual_server CLI11::CLI11
  PRIVATE roadlux::protocol_cli roadlux::scenarios roadlux::warnings roadlux::sanitizers fmt::fmt nlohmann_json::nlohmann_json)

add_executable(roadlux cli/main.cpp)
target_compile_definitions(roadlux PRIVATE ROADLUX_VERSION="${PROJECT_VERSION}")
target_link_libraries(roadlux PRIVATE roadlux::visual_server_cli roadlux::protocol_cli roadlux::scenarios_cli roadlux::sessions roadlux::headlamps_cli roadlux::btf_cli roadlux::warnings
  roadlux::sanitizers)
add_dependencies(roadlux roadlux_resources)
install(TARGETS roadlux RUNTIME DESTINATION bin)
roadlux_add_resources(DESTINATION plots FILES tools/plot_fog.py tools/plot_btf_sweep.py tools/flip_eval.py)
# The shipped BTF road materials (scripts/make_road_materials.sh; provenance in materials/PROVENANCE.md).
roadlux_add_resources(DESTINATION materials FILES materials/asphalt-dry.btfc materials/asphalt-dry-pca.btfc materials/asphalt-wet.btfc
  materials/asphalt-wet-pca.btfc materials/marking-paint.btfc materials/marking-paint-pca.btfc)
