// Adds the glare veil's far part (glare.frag, reduced resolution with a margin of one texel
// a side, so that every pixel interpolates between texel centres) to the HDR colour,
// bilinearly upsampled (additive blend); uv_from_ndc maps the frame's NDC to the texture.
in vec2 v_ndc;
layout(binding = 8) uniform sampler2D veil_far_pass;
layout(location = 0) uniform vec4 uv_from_ndc;
layout(location = 0) out vec4 out_luminance;
void main() { out_luminance = vec4(vec3(texture(veil_far_pass, v_ndc * uv_from_ndc.xy + uv_from_ndc.zw).r), 0.0); }
