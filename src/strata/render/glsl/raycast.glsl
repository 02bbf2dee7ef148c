// Compositing: ray-box entry and exit, jittered start, empty-space skipping over the min-max
// brick grid (the first visible brick from the entry pass, entry_pass.h, then brick by brick;
// samples stay on the same lattice, so skipping changes no pixel), front-to-back
// compositing with opacity correction, early ray termination, and the first hit's uvw.

vec2 intersect_box(vec3 ro, vec3 rd) {
  vec3 d = mix(rd, vec3(1e-12), lessThan(abs(rd), vec3(1e-12)));
  vec3 inv = 1.0 / d;
  vec3 ta = (-0.5 * u_extent - ro) * inv, tb = (0.5 * u_extent - ro) * inv;
  vec3 lo = min(ta, tb), hi = max(ta, tb);
  return vec2(max(max(lo.x, lo.y), lo.z), min(min(hi.x, hi.y), hi.z));
}

void main() {
  int col = int(gl_FragCoord.x), frow = int(gl_FragCoord.y);
  vec2 ndc = gl_FragCoord.xy / u_viewport * 2.0 - 1.0;
  float aspect = u_viewport.x / u_viewport.y;
  vec3 ro, rd;
  if (u_ortho != 0) {
    ro = u_eye + (ndc.x * aspect * u_ortho_half) * u_right + (ndc.y * u_ortho_half) * u_up;
    rd = u_forward;
  } else {
    ro = u_eye;
    rd = normalize(u_forward + (ndc.x * aspect * u_tan_half_fov) * u_right +
                   (ndc.y * u_tan_half_fov) * u_up);
  }
  out_first_hit = vec4(0);
  out_pick_layer = -1.0;
  vec2 tt = intersect_box(ro, rd);
  float t0 = max(tt.x, 0.0);
  if (tt.y <= t0) {
    out_color = u_background;
    return;
  }
  float start = t0 + (u_jitter != 0 ? pixel_jitter(col, frow) : 0.0) * u_step;
  vec4 acc = vec4(0);
  bool hit = false;
  float t_hit = 0.0;
#if defined(PICKING) && defined(HAS_UVW)
  float t_cross = -1.0;   // the first sample at or above the hit threshold
  bool hit_weighted = true;  // found where the uvw's valid weight reaches one half
#endif
  vec3 inv_d = 1.0 / mix(rd, vec3(1e-12), lessThan(abs(rd), vec3(1e-12)));
  float t_brick_exit = -1.0;  // where the ray leaves the brick it last looked up
#ifdef EFFECT_DISPLACEMENT
  int disp_layer = displacement_layer();
#endif
  // Two nested loops, because llvmpipe runs SIMD lanes in lockstep and both sides of every
  // branch: the inner loop only advances over samples the transfer function makes transparent
  // (one fetch and a table lookup each, empty bricks skipped), the outer body shades and textures
  // a visible sample.  The expensive part then runs once per round of visible samples of the
  // lanes instead of on every step.
  int i = 0;
  if (u_entry_on != 0) {
    // Start a step before the first visible brick, on the same sample lattice.
    float te = min(texelFetch(u_entry, ivec2(gl_FragCoord.xy), 0).r, tt.y + u_step);
    i = max(0, int(floor((te - start) / u_step)) - 1);
  }
  for (int round = 0; round < 1 << 20; ++round) {
    bool found = false;
    Sample s;
    vec4 c;
#ifdef TEXTURING
    Uvw q;
#endif
#ifdef EFFECT_DISPLACEMENT
    // A third loop level for displacement: most candidates lie in the band in front of the
    // displaced layer and stay transparent after the shift, so they only pay for the uvw
    // lookup, the height and the second volume fetch; the shading below runs once per visible
    // sample (llvmpipe runs a loop's body for all lanes until every lane has left it).
    for (int cand = 0; cand < 1 << 20; ++cand) {
      found = false;
#endif
    for (; i < 1 << 20; ++i) {
      float t = start + float(i) * u_step;
      if (t >= tt.y) break;
      vec3 tc = to_tc(ro + t * rd);
      // The brick is looked up only when the ray leaves the last one it looked up.
      if (u_skip != 0 && t >= t_brick_exit) {
        // Float, not an integer division: llvmpipe has no SIMD integer divide.
        ivec3 b = clamp(ivec3(tc * u_brick_scale), ivec3(0), u_brick_count - 1);
        vec3 lo = (vec3(b * u_brick_size) / vec3(u_dims) - 0.5) * u_extent;
        vec3 hi = (vec3((b + 1) * u_brick_size) / vec3(u_dims) - 0.5) * u_extent;
        vec3 tmax = max((lo - ro) * inv_d, (hi - ro) * inv_d);
        t_brick_exit = min(min(tmax.x, tmax.y), tmax.z);
        if (texelFetch(u_bricks, b, 0).r == 0u) {
          i = max(i, int(ceil((t_brick_exit - start) / u_step)) - 1);  // next sample on the lattice
          continue;
        }
      }
      s.p = ro + t * rd;
      s.tc = tc;
      s.t = t;
#ifdef EFFECT_DISPLACEMENT
      // The value and its neighbourhood maximum in one fetch (update_dilated).
      vec2 vd = u_value_map.x + u_value_map.y * texture(u_dilated, tc).rg;
      s.value = vd.x;
#else
      s.value = sample_value(tc);
#endif
#ifdef PICKING
#ifdef HAS_UVW
      // The first hit is where the parametrized region begins, not where the intensity
      // crosses: a transfer function that starts below the parametrized isovalue puts the
      // crossing in a band of voxels without uvw, whose lookups hold one corner's <u,v> or
      // have none (holes and flat patches in a painted cutaway).  Within u_pick_reach of the
      // crossing, whatever lies between; past it (an object in front without uvw, a sheet
      // thinner than a voxel) the crossing stands, as before.  The reach first, as in
      // cpu_sampler.cpp's first_hit.
      if (!hit && t_cross >= 0.0 && t - t_cross > u_pick_reach) {
        hit = true;
        t_hit = t_cross;
        hit_weighted = false;
      } else if (!hit && s.value >= u_hit_threshold) {
        if (t_cross < 0.0) t_cross = t;
        if (uvw_valid_weight(tc) >= 0.5) {
          hit = true;
          t_hit = t;
        }
      }
#else
      if (!hit && s.value >= u_hit_threshold) {
        hit = true;
        t_hit = t;
      }
#endif
#endif
#ifdef EFFECT_DISPLACEMENT
      // Candidates also where displacement could move the layer's data in: the neighbourhood
      // maximum reaches the layer's range (see displacement_layer(), update_dilated).  Without
      // empty-space skipping every sample is one (the reference the tests compare with).
      if (maybe_visible(s.value) ||
          (disp_layer >= 0 && (u_skip == 0 || in_value_range(disp_layer, s.value) ||
                               vd.y >= u_layer_range[disp_layer].x))) {
        found = true;
        break;
      }
#else
      if (maybe_visible(s.value)) {
        found = true;
        break;
      }
#endif
    }
#ifdef EFFECT_DISPLACEMENT
      if (!found) break;
      ++i;
      // One 8-tap uvw lookup per sample, shared by displacement and the texture layers.
      q = sample_uvw(s.tc);
      displace(q, disp_layer, s);
      c = classify(s.value);
      if (c.a > 0.0) break;
      found = false;
    }
    if (!found) break;
#else
    if (!found) break;
    ++i;
    c = classify(s.value);
    // A sample without opacity composites nothing, whatever its texture: every effect only
    // scales the opacity.  (llvmpipe then skips the rest when no lane of the group needs it.)
    if (c.a <= 0.0) continue;
#ifdef TEXTURING
    // One 8-tap uvw lookup per sample, shared by the texture layers.
    q = sample_uvw(s.tc);
#endif
#endif
    Surface m;
    m.diffuse = c.rgb;
    m.alpha = c.a;
    vec3 g = value_gradient(s.tc);
    m.normal = dot(g, g) > 0.0 ? -normalize(g) : vec3(0);
    m.lit = true;
    m.tam = false;
    m.tam_uv = vec2(0);
    m.tam_lod = 0.0;
#ifdef TEXTURING
    texture_layers(s, q, m);
#endif
#ifdef ILLUMINATION
    vec3 rgb = shade_volumetric(m, rd, s.tc);
#else
    vec3 rgb = shade(m, rd);
#endif
    float a = 1.0 - pow(1.0 - clamp(m.alpha, 0.0, 1.0), u_step_voxels);
    acc.rgb += (1.0 - acc.a) * a * rgb;
    acc.a += (1.0 - acc.a) * a;
    if (u_early != 0 && acc.a > 0.99) break;
  }
  // The first hit, refined by bisection after the loop (inside, it would cost on every step),
  // only for frames that are picked from: on llvmpipe a branch runs masked for all lanes, so
  // this block costs every pixel its fetches, hit or not (18 % of a plain cranium frame).
#ifdef PICKING
#ifdef HAS_UVW
  // The ray ended between the crossing and the parametrized region (early termination: an
  // opaque band in front of it): the rest of the search, on the same sample lattice.
  if (!hit && t_cross >= 0.0) {
    for (float t = t_cross + u_step; t - t_cross <= u_pick_reach && t < tt.y; t += u_step) {
      vec3 tc = to_tc(ro + t * rd);
      if (sample_value(tc) >= u_hit_threshold && uvw_valid_weight(tc) >= 0.5) {
        hit = true;
        t_hit = t;
        break;
      }
    }
    if (!hit) {
      hit = true;
      t_hit = t_cross;
      hit_weighted = false;
    }
  }
#endif
  if (hit) {
    float lo = max(t_hit - u_step, t0), hi = t_hit;
    for (int k = 0; k < 6; ++k) {
      float mid = 0.5 * (lo + hi);
      vec3 tm = to_tc(ro + mid * rd);
      bool inside = sample_value(tm) >= u_hit_threshold;
#ifdef HAS_UVW
      inside = inside && (!hit_weighted || uvw_valid_weight(tm) >= 0.5);
#endif
      if (inside) hi = mid; else lo = mid;
    }
#ifdef HAS_UVW
    Uvw q = sample_uvw(to_tc(ro + hi * rd));
    out_first_hit = q.valid ? vec4(q.uvw, 1.0) : vec4(0);
    // The layer the paint tools write into (paint.h): the texture layer at the first hit.
    if (q.valid) out_pick_layer = float(select_layer(sample_value(to_tc(ro + hi * rd)), q.uvw.z));
#else
    out_first_hit = vec4(to_tc(ro + hi * rd), 0.0);
#endif
  }
#endif
  out_color = vec4(acc.rgb + (1.0 - acc.a) * u_background.rgb * u_background.a,
                   acc.a + (1.0 - acc.a) * u_background.a);
}
