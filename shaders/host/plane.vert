#version 450
// examples/embed.rs: the host engine's own geometry, a ground plane z = height spanning
// [-half, half]^2, drawn in the same rendering as furprt's shells. Not part of furprt.
layout(push_constant) uniform Push {
    mat4 mvp;
    vec4 colour;
    float half_size;
    float height;
} pc;
layout(location = 0) out vec2 world_xy;
void main() {
    const vec2 corners[6] = vec2[](vec2(-1, -1), vec2(1, -1), vec2(1, 1),
                                   vec2(-1, -1), vec2(1, 1), vec2(-1, 1));
    vec2 xy = corners[gl_VertexIndex] * pc.half_size;
    world_xy = xy;
    gl_Position = pc.mvp * vec4(xy, pc.height, 1.0);
}
