// Entry pass: the ray parameter t of the face point on this pixel's ray, in the ray caster's
// measure (raycast.glsl: ro + t rd, rd of unit length; orthographic rays start on the eye's
// plane).  The depth test keeps the nearest face.
in vec3 v_position;
uniform vec3 u_eye, u_forward;
uniform int u_ortho;
layout(location = 0) out float out_t;
void main() {
  out_t = u_ortho != 0 ? dot(v_position - u_eye, u_forward) : length(v_position - u_eye);
}
