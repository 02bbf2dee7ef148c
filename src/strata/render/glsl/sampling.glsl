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

// The trilinear weight (of 1) of the valid corners at tc: the parametrized region's
// indicator, filtered.  Picking takes the first hit where it reaches one half (raycast.glsl).
float uvw_valid_weight(vec3 tc) {
  vec3 x = tc * vec3(u_uvw_dims) - 0.5;
  vec3 b = floor(x);
  vec3 f = x - b, g = 1.0 - f;
  ivec3 i0 = ivec3(b);
  float sum = 0.0;
  for (int m = 0; m < 4; ++m) {
    ivec3 at = clamp(i0 + ivec3(1, m & 1, m >> 1), ivec3(0), u_uvw_dims - ivec3(0, 1, 1));
    uvec4 t = texelFetch(u_uvw, at, 0);
    float yz = ((m & 1) != 0 ? f.y : g.y) * ((m & 2) != 0 ? f.z : g.z);
    // The texel's two x-neighbours' valid flags (the high halves of .y and .w).
    sum += yz * (g.x * step(0.5, unpackUnorm2x16(t.y).y) + f.x * step(0.5, unpackUnorm2x16(t.w).y));
  }
  return sum;
}

// The 8 corners with their trilinear weights; only valid corners and (seam-aware) only those on
// the reference corner's side: |du| and |dv| below tau, the reference being the valid corner of
// largest weight (a positive one).  The normaliser is at least the reference's weight, so never 0.
Uvw sample_uvw(vec3 tc) {
  vec3 x = tc * vec3(u_uvw_dims) - 0.5;
  vec3 b = floor(x);
  vec3 f = x - b;
  ivec3 i0 = ivec3(b);
  vec4 c[8];
  // The reference corner's value is kept, not its index: c[ref] with a run-time index would
  // put the arrays in memory (llvmpipe gathers it per lane); with constant indices the unrolled
  // loops keep them in registers.
  vec4 r = vec4(0);
  float best = 0.0;  // a corner of weight 0 cannot be the reference (W would be 0)
  // A texel of u_uvw holds the x-neighbours clamp(x - 1) and clamp(x) (Renderer::set_uvw):
  // four fetches give the 8 corners, which is what the lookup's cost on llvmpipe scales with.
  for (int m = 0; m < 4; ++m) {
    ivec3 at = clamp(i0 + ivec3(1, m & 1, m >> 1), ivec3(0), u_uvw_dims - ivec3(0, 1, 1));
    uvec4 t = texelFetch(u_uvw, at, 0);
    c[2 * m] = vec4(unpackUnorm2x16(t.x), unpackUnorm2x16(t.y));
    c[2 * m + 1] = vec4(unpackUnorm2x16(t.z), unpackUnorm2x16(t.w));
  }
  vec3 g = 1.0 - f;
  for (int k = 0; k < 8; ++k) {
    float wk = ((k & 1) != 0 ? f.x : g.x) * ((k & 2) != 0 ? f.y : g.y) * ((k & 4) != 0 ? f.z : g.z);
    if (c[k].a > 0.5 && wk > best) {
      best = wk;
      r = c[k];
    }
  }
  Uvw q;
  q.valid = best > 0.0;
  q.uvw = vec3(0);
  q.gu = q.gv = q.gw = vec3(0);
  if (!q.valid) return q;
  // The used corners as (u, v, w, 1), the others 0: the trilinear interpolant of these is
  // (A, W), the weighted sum and the weight of the used corners, and its derivatives come from
  // the same lerps (seven for the value, nine more for the three partial derivatives) instead
  // of eight weights and their gradients accumulated corner by corner.
  // Seam aware: a corner one period away (u = 0 against u = 1 at the same v: the two sides of
  // a single seam path) is used with the period taken off, so that the reference side's map
  // continues linearly into the seam's cell instead of holding still there (a one-voxel band of
  // one texel's colour); a corner of any other jump is dropped (cpu_sampler.h).
  vec4 m[8];
  for (int k = 0; k < 8; ++k) {
    bool use = c[k].a > 0.5;
    if (u_filter == 0) {
      vec2 d = c[k].xy - r.xy;
      // The nearest period: 0 within tau, +-1 one period away; a jump it leaves at tau or more
      // is dropped below (with tau <= 0.5, round() is 0 wherever |d| < tau).  Tau above 0.5
      // would call every jump one period: no unwrap then.
      vec2 s = u_tau <= 0.5 ? round(d) : vec2(0);
      use = use && all(lessThan(abs(d - s), vec2(u_tau)));
      c[k].xy -= s;
    }
    m[k] = use ? vec4(c[k].xyz, 1.0) : vec4(0);
  }
  vec4 x00 = mix(m[0], m[1], f.x), x10 = mix(m[2], m[3], f.x);
  vec4 x01 = mix(m[4], m[5], f.x), x11 = mix(m[6], m[7], f.x);
  vec4 y0 = mix(x00, x10, f.y), y1 = mix(x01, x11, f.y);
  vec4 T = mix(y0, y1, f.z);
  vec4 dx = mix(mix(m[1] - m[0], m[3] - m[2], f.y), mix(m[5] - m[4], m[7] - m[6], f.y), f.z);
  vec4 dy = mix(x10 - x00, x11 - x01, f.z);
  vec4 dz = y1 - y0;
  float W = T.w;  // at least the reference's weight, so never 0
  q.uvw = T.xyz / W;
  vec3 to_model = vec3(u_uvw_dims) / (u_extent * W);
  vec3 dW = vec3(dx.w, dy.w, dz.w);
  q.gu = (vec3(dx.x, dy.x, dz.x) - q.uvw.x * dW) * to_model;
  q.gv = (vec3(dx.y, dy.y, dz.y) - q.uvw.y * dW) * to_model;
  q.gw = (vec3(dx.z, dy.z, dz.z) - q.uvw.z * dW) * to_model;
  return q;
}
