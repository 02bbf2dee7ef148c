// Alpha mapping (Fig. 10: cutaways): the texture's alpha scales the opacity.
void effect_alpha(int L, vec4 tex, inout Surface m) { m.alpha *= mix(1.0, tex.a, u_layer_fx[L].z); }
