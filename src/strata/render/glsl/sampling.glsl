// Sampling: the intensity volume (hardware trilinear) and the uvw volume through the seam-aware
// trilinear filter of [UBAT] §4 / Fig. 7 (algorithms.md §7.1), whose analytic derivative gives
// the gradients of u, v, w for free (bump mapping, mip selection, displacement direction).

// The volume texture is 16-bit normalized: value = min + span * texel.
float sample_value(vec3 tc) { return u_value_map.x + u_value_map.y * texture(u_volume, tc).r; }

// Gradient of the intensity in model units: central differences one voxel apart.  The central
// difference of the trilinear interpolant one voxel apart is the trilinear interpolant of the
// voxels' central differences, so one filtered fetch of those (precomputed by set_volume, in
// units of the value span) gives the same gradient as six fetches of the volume.
vec3 value_gradient(vec3 tc) {
  vec3 d = texture(u_gradient, tc).xyz;
  return d * u_value_map.y * vec3(u_dims) / (2.0 * u_extent);
}

struct Uvw {
  bool valid;
  vec3 uvw;
  vec3 gu, gv, gw;  // model-space gradients
};

// The 8 corners with their trilinear weights; only valid corners and (seam-aware) only those on
// the reference corner's side: |du| and |dv| below tau, the reference being the valid corner of
// largest weight.  The normaliser is at least the reference's weight, so never 0.
Uvw sample_uvw(vec3 tc) {
  vec3 x = tc * vec3(u_dims) - 0.5;
  vec3 b = floor(x);
  vec3 f = x - b;
  ivec3 i0 = ivec3(b);
  vec4 c[8];
  float w[8];
  vec3 dw[8];
  // The reference corner's value is kept, not its index: c[ref] with a run-time index would
  // put the arrays in memory (llvmpipe gathers it per lane); with constant indices the unrolled
  // loops keep them in registers.
  vec4 r = vec4(0);
  float best = -1.0;
  // A texel of u_uvw holds the x-neighbours clamp(x - 1) and clamp(x) (Renderer::set_uvw):
  // four fetches give the 8 corners, which is what the lookup's cost on llvmpipe scales with.
  for (int m = 0; m < 4; ++m) {
    ivec3 at = clamp(i0 + ivec3(1, m & 1, m >> 1), ivec3(0), u_dims - ivec3(0, 1, 1));
    uvec4 t = texelFetch(u_uvw, at, 0);
    c[2 * m] = vec4(unpackUnorm2x16(t.x), unpackUnorm2x16(t.y));
    c[2 * m + 1] = vec4(unpackUnorm2x16(t.z), unpackUnorm2x16(t.w));
  }
  for (int k = 0; k < 8; ++k) {
    ivec3 o = ivec3(k & 1, (k >> 1) & 1, (k >> 2) & 1);
    vec3 of = vec3(o);
    vec3 wa = mix(1.0 - f, f, of);
    vec3 s = of * 2.0 - 1.0;
    w[k] = wa.x * wa.y * wa.z;
    dw[k] = vec3(s.x * wa.y * wa.z, wa.x * s.y * wa.z, wa.x * wa.y * s.z);
    if (c[k].a > 0.5 && w[k] > best) {
      best = w[k];
      r = c[k];
    }
  }
  Uvw q;
  q.valid = best >= 0.0;
  q.uvw = vec3(0);
  q.gu = q.gv = q.gw = vec3(0);
  if (!q.valid) return q;
  float W = 0.0;
  vec3 A = vec3(0), dW = vec3(0), dAu = vec3(0), dAv = vec3(0), dAw = vec3(0);
  for (int k = 0; k < 8; ++k) {
    bool use = c[k].a > 0.5;
    if (u_filter == 0) use = use && abs(c[k].x - r.x) < u_tau && abs(c[k].y - r.y) < u_tau;
    if (!use) continue;
    W += w[k];
    A += w[k] * c[k].xyz;
    dW += dw[k];
    dAu += dw[k] * c[k].x;
    dAv += dw[k] * c[k].y;
    dAw += dw[k] * c[k].z;
  }
  q.uvw = A / W;
  vec3 to_model = vec3(u_dims) / u_extent;
  q.gu = (dAu - q.uvw.x * dW) / W * to_model;
  q.gv = (dAv - q.uvw.y * dW) / W * to_model;
  q.gw = (dAw - q.uvw.z * dW) / W * to_model;
  return q;
}
