// 3D solid textures filling regions (Fig. 1b, 8b): procedural brick, wood or marble at the
// sample's position, blended into the 2D texture near the boundary: 2D weight smoothstep(w0,w1,w).
layout(binding = 10) uniform sampler3D u_noise;  // value noise, 64^3, wraps (textures.h)
layout(binding = 11) uniform sampler3D u_fbm;    // fbm3 baked, 128^3, 8 texels per cell, wraps

// Value noise with smoothstep fades in one hardware trilinear fetch: shifting the sample point
// within its lattice cell to i + smoothstep(f) makes the filter's linear weights the fades.
// Eight hashes of the lattice corners per octave made marble (four octaves) cost 0.12 of a plain
// frame on llvmpipe; so does a fetch per octave, so the four octaves are baked into one texture
// (textures.h, fbm_texels: 8 texels per noise cell, repeating every 16 cells, beyond a default
// scene's extent; texel x holds fbm3(x / 8)).
float noise3(vec3 p) {
  vec3 i = floor(p), f = fract(p);
  f = f * f * (3.0 - 2.0 * f);
  return texture(u_noise, (i + f + 0.5) / 64.0).r;
}

// 0.5 noise(p) + 0.25 noise(2p) + 0.125 noise(4p) + 0.0625 noise(8p), in [0, 0.9375).
float fbm3(vec3 p) { return texture(u_fbm, (p * 8.0 + 0.5) / 128.0).r; }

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
