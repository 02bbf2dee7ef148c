// Shading: two-sided Blinn-Phong with the gradient normal (bump-mapped by the texture layer), or
// the tonal art map's hatching chosen by the same intensity.
vec3 shade(Surface m, vec3 rd) {
  if (!m.lit) return m.diffuse;
  if (dot(m.normal, m.normal) == 0.0) return m.diffuse * (u_light.x + u_light.y);
  vec3 n = m.normal, v = -rd;
  if (dot(n, v) < 0.0) n = -n;
  float nl = max(dot(n, u_light_dir), 0.0);
  float spec = pow(max(dot(n, normalize(u_light_dir + v)), 0.0), u_light.w);
  float intensity = u_light.x + u_light.y * nl;
#ifdef EFFECT_TAM
  if (m.tam) return tam_color(m, intensity);
#endif
  return m.diffuse * intensity + vec3(u_light.z * spec);
}
