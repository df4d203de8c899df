// Shell level of detail (src/render/lod.rs): drawn shell j of a level with groups of k shells
// stands for the volume's shells [j k, min(j k + k, S)). It sits at their middle height, takes
// its light from their middle shell, and its alpha from layer `offset + j` of the density array
// (the group's combined opacity); at k = 1 it is shell j itself.
#ifndef FURPRT_LOD_GLSL
#define FURPRT_LOD_GLSL

struct LodShell {
    float height;      // in shell spacings above the skin (k = 1: j + 1/2)
    uint light_shell;  // the shell whose light it takes
    uint alpha_layer;  // the density-array layer of its alpha
};

LodShell lod_shell(uint j, uint k, uint offset, uint shells) {
    uint start = j * k;
    uint end = min(start + k, shells);
    LodShell r;
    r.height = 0.5 * float(start + end);
    r.light_shell = start + (end - start) / 2u;
    r.alpha_layer = k == 1u ? j : offset + j;
    return r;
}

#endif
