#version 450
// examples/embed.rs: a two-tone checkerboard so the host's plane is recognisable in the image.
layout(push_constant) uniform Push {
    mat4 mvp;
    vec4 colour;
    float half_size;
    float height;
} pc;
layout(location = 0) in vec2 world_xy;
layout(location = 0) out vec4 out_colour;
void main() {
    ivec2 cell = ivec2(floor(world_xy / 20.0));
    float k = ((cell.x + cell.y) & 1) == 0 ? 1.0 : 0.8;
    out_colour = vec4(pc.colour.rgb * k, 1.0);
}
