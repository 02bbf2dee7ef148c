// Entry pass (entry_pass.h): the faces of the visible bricks, in model space.
layout(location = 0) in vec3 a_position;
uniform mat4 u_view_projection;
out vec3 v_position;
void main() {
  v_position = a_position;
  gl_Position = u_view_projection * vec4(a_position, 1.0);
}
