// Classification: the 1D transfer function (RGBA keypoints baked into a 256-entry table).
vec4 classify(float value) {
  float x = clamp((value - u_tf_range.x) / (u_tf_range.y - u_tf_range.x), 0.0, 1.0);
  return texture(u_tf, (x * 255.0 + 0.5) / 256.0);
}
