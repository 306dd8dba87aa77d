// Adds the ego beams' airlight (airlight_march.frag, reduced resolution) to the HDR colour,
// bilinearly upsampled (additive blend).
in vec2 v_ndc;
layout(binding = 8) uniform sampler2D airlight_pass;
layout(location = 0) out vec4 out_luminance;
void main() { out_luminance = vec4(vec3(texture(airlight_pass, v_ndc * 0.5 + 0.5).r), 0.0); }
