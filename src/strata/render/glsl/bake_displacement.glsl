// Baked displacement (DisplacementMode::baked, Renderer::render): the displaced volume, one
// displace() per voxel of one slice (u_bake_slice) into an R16 target of the volume's
// quantization.  The frames then ray-cast it like an undisplaced volume.  Assembled after
// common, sampling, texture_coords and effect_displacement; the caller sets the camera uniforms
// so that layer_coords' footprint is a voxel (the height texture's mip level for that spacing).
uniform int u_bake_slice;
layout(binding = 13) uniform usampler3D u_reach;  // valid_within_reach: 0 where none is valid

void main() {
  vec3 tc = vec3(gl_FragCoord.xy, float(u_bake_slice) + 0.5) / vec3(u_dims);
  Sample s;
  s.tc = tc;
  s.p = (tc - 0.5) * u_extent;
  s.t = 1.0;
  s.value = sample_value(tc);  // the voxel's own value: a texel centre
  out_color = vec4((s.value - u_value_map.x) / u_value_map.y, 0.0, 0.0, 1.0);
  // No valid uvw in any cell around the voxel: no sample near it is displaced.
  if (texelFetch(u_reach, ivec3(gl_FragCoord.xy, u_bake_slice), 0).r == 0u) return;
  Uvw q = sample_uvw(tc);
  // A voxel just outside the parametrized object has no valid uvw at its centre, but the ray
  // caster's samples between it and the object do (per_sample displaces them): take the first of
  // the 8 uvw cells around it that has a valid corner, in a fixed order.
  for (int k = 0; k < 8; ++k) {
    if (q.valid) break;
    vec3 o = vec3(float(k & 1), float((k >> 1) & 1), float(k >> 2)) - 0.5;
    q = sample_uvw(tc + o / vec3(u_uvw_dims));
  }
  displace(q, displacement_layer(), s);
  out_color = vec4((s.value - u_value_map.x) / u_value_map.y, 0.0, 0.0, 1.0);
}
