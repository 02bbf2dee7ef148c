// 3D solid textures filling regions (Fig. 1b, 8b): procedural brick, wood or marble at the
// sample's position, blended into the 2D texture near the boundary: 2D weight smoothstep(w0,w1,w).
float noise3(vec3 p) {
  vec3 i = floor(p), f = fract(p);
  f = f * f * (3.0 - 2.0 * f);
  float n = 0.0;
  for (int k = 0; k < 8; ++k) {
    vec3 o = vec3(k & 1, (k >> 1) & 1, (k >> 2) & 1);
    uvec3 g = uvec3(ivec3(i + o) + 1024);
    float r = float(hash32(g.x + hash32(g.y + hash32(g.z))) >> 8) / 16777216.0;
    vec3 w = mix(1.0 - f, f, o);
    n += r * w.x * w.y * w.z;
  }
  return n;
}

float fbm3(vec3 p) {
  return 0.5 * noise3(p) + 0.25 * noise3(2.0 * p) + 0.125 * noise3(4.0 * p) +
         0.0625 * noise3(8.0 * p);
}

// Only the kinds the scene's layers use are compiled in (SOLID_BRICK, SOLID_WOOD, SOLID_MARBLE):
// the others' code, taken or not, made llvmpipe's whole sample loop slower.
vec3 solid_color(int kind, vec3 x) {
#ifdef SOLID_BRICK
  if (kind == 1) {  // brick: running bond in xz, mortar lines
    vec3 b = x * vec3(1.0, 2.0, 2.0);
    b.x += 0.5 * floor(b.z);
    vec3 f = fract(b);
    bool mortar = f.x < 0.06 || f.z < 0.1;
    return mortar ? vec3(0.8, 0.78, 0.72) : vec3(0.62, 0.22, 0.14) * (0.8 + 0.4 * noise3(8.0 * x));
  }
#endif
#ifdef SOLID_WOOD
  if (kind == 2) {  // wood: rings around the z axis, perturbed
    float r = length(x.xy) * 3.0 + 0.8 * fbm3(x * 2.0);
    float ring = fract(r);
    return mix(vec3(0.72, 0.5, 0.28), vec3(0.45, 0.27, 0.12), smoothstep(0.3, 0.7, ring));
  }
#endif
#ifdef SOLID_MARBLE
  if (kind == 3) {  // marble veins
    float v = 0.5 + 0.5 * sin(6.0 * x.x + 8.0 * fbm3(x * 1.5));
    return mix(vec3(0.35, 0.36, 0.4), vec3(0.93, 0.92, 0.9), pow(v, 0.6));
  }
#endif
  return vec3(0.5);
}

void effect_solid(int L, Uvw q, Sample s, inout Surface m) {
  vec4 S = u_layer_solid[L];
  float t = smoothstep(S.z, S.w, q.uvw.z);
  // Near the boundary (t = 1) the 2D texture alone shows: the solid is not evaluated there.
  if (t < 1.0) m.diffuse = mix(solid_color(int(S.x + 0.5), s.tc * S.y), m.diffuse, t);
}
