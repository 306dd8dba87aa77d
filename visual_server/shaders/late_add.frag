// The late additions (late_add.glsl) blended into the HDR colour (additive).
in vec2 v_ndc;
layout(location = 0) out vec4 out_luminance;
void main() { out_luminance = vec4(vec3(late_luminance(v_ndc)), 0.0); }
