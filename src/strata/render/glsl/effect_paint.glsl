// Paint overlay (Figs. 10, 14: cutaways, colour brush, labels; paint.h): per layer, w_layers
// colour images composited over the surface colour and w_layers opacity factors, looked up at the
// layer's own <u,v> (not the tiled texture coordinates) in the array layer picked by w.
layout(binding = 7) uniform sampler2DArray u_paint;
uniform int u_layer_paint[MAX_LAYERS];  // first image of the layer's overlay, -1: none

void effect_paint(int L, Uvw q, inout Surface m) {
  int wl = max(u_layer_tex[L].z, 1);
  int k = min(int(q.uvw.z * float(wl)), wl - 1);
  float base = float(u_layer_paint[L]);
  vec4 c = textureLod(u_paint, vec3(q.uvw.xy, base + float(k)), 0.0);
  float opacity = textureLod(u_paint, vec3(q.uvw.xy, base + float(wl + k)), 0.0).r;
  m.diffuse = mix(m.diffuse, c.rgb, c.a);
  m.alpha *= opacity;
}
