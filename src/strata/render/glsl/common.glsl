// Uniforms and helpers shared by the ray caster's snippets.  Model space: the volume's box
// centred at 0, longest side 1; tc = p / u_extent + 0.5 (see cpu_sampler.h, the CPU twin).
layout(location = 0) out vec4 out_color;
layout(location = 1) out vec4 out_first_hit;  // first-hit u, v, w, valid (picking, tests)
layout(location = 2) out float out_pick_layer;  // texture layer at the first hit, -1: none

layout(binding = 0) uniform sampler3D u_volume;
layout(binding = 1) uniform sampler1D u_tf;
layout(binding = 2) uniform usampler3D u_bricks;
layout(binding = 3) uniform usampler3D u_uvw;  // x-neighbour pairs of 16-bit uvw (set_uvw)
layout(binding = 4) uniform sampler2DArray u_textures;
layout(binding = 5) uniform sampler2DArray u_tam;
layout(binding = 6) uniform sampler3D u_dilated;  // value, max around it (displacement)
layout(binding = 8) uniform sampler3D u_gradient;  // voxel central differences (set_volume)
layout(binding = 15) uniform sampler2D u_entry;   // first visible brick's t (entry_pass.h)
uniform int u_entry_on;

uniform ivec3 u_dims;
uniform ivec3 u_uvw_dims;  // the uvw grid, over the volume's box (the same or coarser)
uniform vec3 u_extent;
uniform vec2 u_viewport;
uniform vec3 u_eye, u_right, u_up, u_forward;
uniform float u_tan_half_fov;
uniform int u_ortho;
uniform float u_ortho_half;
uniform float u_step;         // model units
uniform float u_step_voxels;  // for opacity correction
uniform int u_jitter, u_early, u_skip;
uniform ivec3 u_brick_count;
uniform int u_brick_size;
uniform vec3 u_brick_scale;  // u_dims / u_brick_size
uniform vec2 u_tf_range;
uniform vec2 u_value_map;  // min, span of the intensities (the volume texture is R16)
uniform float u_hit_threshold;
uniform float u_pick_reach;  // model units past the crossing to look for uvw (pick_reach())
uniform int u_filter;  // 0 seam-aware, 1 trilinear
uniform float u_tau;
uniform vec4 u_background;
uniform vec3 u_light_dir;  // world space, towards the light
uniform vec4 u_light;      // ambient, diffuse, specular, shininess
uniform int u_debug;       // 0 none, 1 uvw as rgb, 2 checkerboard
uniform float u_tex_size, u_tam_size;

const int MAX_LAYERS = 4;
uniform int u_layer_count;
uniform vec4 u_layer_range[MAX_LAYERS];   // value lo, hi, w lo, hi
uniform ivec4 u_layer_tex[MAX_LAYERS];    // texture, effect bits, paint w layers, detail texture
uniform vec4 u_layer_xform[MAX_LAYERS];   // scale u, scale v, cos, sin
uniform vec4 u_layer_xform2[MAX_LAYERS];  // offset u, offset v, repeat, w_textures
uniform vec4 u_layer_fx[MAX_LAYERS];      // bump strength, displacement (model), alpha strength, -
uniform vec4 u_layer_detail[MAX_LAYERS];  // detail scale, strength, -, -
uniform vec4 u_layer_solid[MAX_LAYERS];   // kind, scale, w0, w1

const int FX_COLOR = 1, FX_BUMP = 2, FX_DISPLACEMENT = 4, FX_TAM = 8, FX_ALPHA = 16;

uint hash32(uint x) {
  x ^= x >> 16;
  x *= 0x7feb352du;
  x ^= x >> 15;
  x *= 0x846ca68bu;
  x ^= x >> 16;
  return x;
}

float pixel_jitter(int col, int frag_row) {
  uint h = hash32(uint(col) + hash32(uint(frag_row)));
  return float(h >> 8) / 16777216.0;
}

vec3 to_tc(vec3 p) { return p / u_extent + 0.5; }

// What a sample carries between the snippets.
struct Sample {
  vec3 p, tc;
  float t, value;
};

// The surface description fed to the shading snippet.
struct Surface {
  vec3 diffuse;
  float alpha;
  vec3 normal;  // unit, or 0 in homogeneous regions
  bool lit;
  bool tam;
  vec2 tam_uv;
  float tam_lod;
};
