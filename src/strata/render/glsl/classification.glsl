// Classification: the 1D transfer function (RGBA keypoints baked into a 256-entry table).
vec4 classify(float value) {
  float x = clamp((value - u_tf_range.x) / (u_tf_range.y - u_tf_range.x), 0.0, 1.0);
  return texture(u_tf, (x * 255.0 + 0.5) / 256.0);
}

// Whether classify(value) can have non-zero opacity.  The linear lookup at table position f
// blends entries floor(f) and floor(f) + 1, the second with weight fract(f), so a visible entry e
// shows for f in (e - 1, e + 1): a run of visible entries [a, b] for f in (a - 1, b + 1).  At
// most 4 such open intervals (renderer.cpp, visible_intervals), compared with constant indices:
// a bit mask indexed per lane made llvmpipe gather from the uniforms on every step.  With more
// runs the closest are merged, which lets more samples through to be classified, never fewer.
const int VISIBLE_INTERVALS = 4;
uniform vec2 u_visible[VISIBLE_INTERVALS];
bool maybe_visible(float value) {
  float f = clamp((value - u_tf_range.x) / (u_tf_range.y - u_tf_range.x), 0.0, 1.0) * 255.0;
  bool v = false;
  for (int k = 0; k < VISIBLE_INTERVALS; ++k) v = v || (f > u_visible[k].x && f < u_visible[k].y);
  return v;
}
