// Reference for benchmarks: one constant colour over the whole target, the fill limit of the
// machine (bench frame reports frames as multiples of it).
layout(location = 0) out vec4 out_luminance;
void main() { out_luminance = vec4(1.0, 0.5, 0.25, 1.0); }
