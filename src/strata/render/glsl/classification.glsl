// Classification: the 1D transfer function (RGBA keypoints baked into a 256-entry table).
vec4 classify(float value) {
  float x = clamp((value - u_tf_range.x) / (u_tf_range.y - u_tf_range.x), 0.0, 1.0);
  return texture(u_tf, (x * 255.0 + 0.5) / 256.0);
}

// Whether classify(value) can have non-zero opacity, from a bit mask of the table (bit i: entry i
// or i + 1 is visible, the two that the linear lookup blends): the sample loop's test, in
// arithmetic only, without a texture fetch per step.
uniform uint u_alpha_mask[8];
bool maybe_visible(float value) {
  float x = clamp((value - u_tf_range.x) / (u_tf_range.y - u_tf_range.x), 0.0, 1.0);
  int i = min(int(x * 255.0), 255);
  return ((u_alpha_mask[i >> 5] >> uint(i & 31)) & 1u) != 0u;
}
