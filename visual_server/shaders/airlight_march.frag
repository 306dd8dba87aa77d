// The airlight of the lamps in fog (HEADLAMP_AIRLIGHT), at reduced resolution: the traffic
// lamps' by the analytic model (fog.glsl), and the ego beams': single scattering along the view
// ray of light that follows each lamp's intensity table (anisotropic; the cut-off shows in the
// fog), L = integral beta I(omega(x)) exp(-beta (x + d(x))) / (4 pi d(x)^2) dx. Equiangular
// samples (Kulla & Fajardo 2012): with x = t_c + h tan(theta) around the ray's closest approach
// to the lamp, dx / d^2 = dtheta / h, so the 1/d^2 peak near the lamp costs nothing and the
// midpoint rule in theta is exact for an isotropic lamp in clear air; only the part of the ray
// in front of the lamp is sampled. Drawn at a reduced
// resolution (added late, bilinearly upsampled: late_add.glsl); fog.z samples a lamp.
in vec2 v_ndc;
in vec3 v_ray;
in vec3 v_origin;
layout(binding = 6) uniform sampler2D scene_depth;
layout(location = 0) out vec4 out_airlight;  // cd/m2

void main() {
  vec3 dir = normalize(v_ray);
  // The ray's length: the surface in the depth buffer, else the ground plane or the fog layer.
  ivec2 full = textureSize(scene_depth, 0);
  vec2 uv = v_ndc * 0.5 + 0.5;
  float depth = texelFetch(scene_depth, clamp(ivec2(uv * vec2(full)), ivec2(0), full - 1), 0).r;
  float ray_len;
  if (depth > 0.0) {
    vec4 q = eyedir_from_clip * vec4(v_ndc, depth, 1.0);
    ray_len = length(q.xyz / q.w - v_origin);
  } else if (dir.z < 0.0) {
    ray_len = (-eye.x - v_origin.z) / dir.z;
  } else {
    ray_len = fog.y / max(dir.z, 1e-3);
  }
  float beta = fog.x;
  int samples = max(int(fog.z + 0.5), 1);
  float L = 0.0;
  int count = int(lamp_count.x + 0.5);
  for (int i = 0; i < count; ++i) {
    if (lamp_data[4 * i + 3].w < 0.5) continue;  // traffic lamps: analytic, below
    vec3 s = lamp_data[4 * i].xyz - v_origin;
    float tc = dot(s, dir);
    float h = max(length(s - tc * dir), 1e-3);
    // Only the part of the ray in front of the lamp (lamp-frame x > 0) can be lit: samples go
    // there. With a the lamp's axis, (x dir - s).a > 0 gives x > s.a / dir.a when dir.a > 0.
    vec3 axis = lamp_data[4 * i + 1].xyz;
    float k = dot(dir, axis), c = dot(s, axis);
    float x0 = 0.0, x1 = ray_len;
    if (k > 1e-6) x0 = max(x0, c / k);
    else if (k < -1e-6) x1 = min(x1, c / k);
    else if (c > 0.0) continue;
    if (x1 <= x0) continue;
    float ta = atan((x0 - tc) / h), tb = atan((x1 - tc) / h);
    float sum = 0.0;
    int layer = int(lamp_data[4 * i + 1].w + 0.5);
    for (int k = 0; k < samples; ++k) {
      float theta = mix(ta, tb, (float(k) + 0.5) / float(samples));
      float x = tc + h * tan(theta);
      vec3 to_lamp = s - x * dir;
      float d = length(to_lamp);
      vec3 l = to_lamp / d;
      vec3 out_dir = vec3(-dot(lamp_data[4 * i + 1].xyz, l), -dot(lamp_data[4 * i + 2].xyz, l), -dot(lamp_data[4 * i + 3].xyz, l));
      sum += lamp_intensity(out_dir, layer) * exp(-beta * (x + d));
    }
    L += beta / (4.0 * kPi * h) * (tb - ta) / float(samples) * sum * lamp_data[4 * i].w;
  }
  L += lamp_airlight(dir, ray_len);  // the traffic lamps, analytic (fog.glsl)
  out_airlight = vec4(L, 0.0, 0.0, 0.0);
}
