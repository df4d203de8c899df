// Shared interface of the shell pipelines: push constants, the per-frame uniform block, and
// the lighting convention.
#ifndef FURPRT_SHELL_IO_GLSL
#define FURPRT_SHELL_IO_GLSL

#define MODE_FRAGMENT 0
#define MODE_TEXTURE 1
#define MODE_FLOOR 2

// Shaded colour = albedo * light / (4 pi): the mean radiance reaching the voxel, linear.
const float INV_4PI = 0.07957747154594767;
// The largest finite f16: light is saturated there rather than overflowing to Inf in the
// RG16F lit array or an RGBA16F target (an environment may be as bright as 1e9).
const float F16_MAX = 65504.0;

#ifndef SHELL_IO_NO_PUSH
layout(push_constant) uniform Push {
    mat4 mvp;            // patch space -> clip (Vulkan: depth 0..1)
    vec2 tile_size;      // patch-space size of one tile (texel_size * width, texel_size * height)
    float half_extent;   // the patch spans [-half_extent, half_extent]^2
    float shell_spacing; // distance between shells
    uint is_skin;        // 1: draw the skin quad at z = 0 instead of shells
    uint lod_group;      // shells per drawn shell (lod.glsl; 1: every shell)
    uint lod_offset;     // the density-array layer of the level's first combined opacity
    uint shells;         // the volume's shells
    float fin_fade;      // the fins' fade (fin.glsl; shell_fin.vert)
    uint fin_slices;     // fins per tile and axis
    uvec2 fin_segments;  // fin segments along x and along y (src/render/fins.rs)
    uint run_shell;      // per-shell bands, fragment mode: the first shell of this draw's run
    uint run_layer;      // of shells with LAYERS layers each, and its first transfer layer
} pc;
#endif

#ifndef SHELL_IO_NO_FRAME
// Per frame: SH coefficients of the environment, packed by 4 (K <= 64), the colours, and the
// strand highlight's terms (strand.glsl; src/render/specular.rs).
layout(set = 0, binding = 3) uniform Frame {
    vec4 e[16];
    vec4 fur_colour;
    vec4 skin_colour;
    vec4 ye[16];         // E Y_i(d): the dominant light's coefficients, packed by 4
    vec4 light;          // xyz: its direction d in patch space, w: E / 4pi
    vec4 eye;            // xyz: the eye in patch space
    vec4 specular;       // rgb: the highlight's colour (0: none), a: the exponent p
    vec4 strand;         // x: the tangent's shift toward the normal
} frame;
#endif

#endif
