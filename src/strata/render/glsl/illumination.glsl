// Volumetric illumination (algorithms.md §6.3 A; [UBAT] Fig. 9): the light volume's directional
// occlusion V (Schott et al.) scales the Phong light, and its forward-scattered light S (Kniss et
// al.) adds the colour that came through the material in front.  The texture colour is in
// m.diffuse already, so textures tint the scattered light too (what Fig. 9d relies on).
layout(binding = 12) uniform sampler3D u_light_volume;  // rgb scattered, a occlusion
uniform vec2 u_illum;         // occlusion strength, scattering weight
uniform vec3 u_light_offset;  // one light voxel towards the light, in tc units

vec3 shade_volumetric(Surface m, vec3 rd, vec3 tc) {
  if (!m.lit) return m.diffuse;
  vec4 L = texture(u_light_volume, tc + u_light_offset);
  float V = mix(1.0, L.a, u_illum.x);
  float intensity = u_light.x + u_light.y;
  float spec = 0.0;
  if (dot(m.normal, m.normal) > 0.0) {
    vec3 n = m.normal, v = -rd;
    if (dot(n, v) < 0.0) n = -n;
    intensity = u_light.x + u_light.y * max(dot(n, u_light_dir), 0.0);
    spec = pow(max(dot(n, normalize(u_light_dir + v)), 0.0), u_light.w);
  }
#ifdef EFFECT_TAM
  if (m.tam) return tam_color(m, V * intensity);
#endif
  vec3 direct = vec3(V * intensity);
  return m.diffuse * mix(direct, L.rgb, u_illum.y) + vec3(u_light.z * spec * V);
}
