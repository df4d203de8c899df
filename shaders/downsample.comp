#version 450
// One level of a mip chain from the level below (src/gpu/downsample.rs): each texel is the
// area-weighted mean of the texels of `src` its footprint covers, the level below being
// max(1, floor(n / 2)) texels a side (Vulkan's level sizes). Along an axis of `n` texels
// halved to `m`, texel x spans [x r, (x + 1) r) of the level below, r = n / m in [1, 3]: at
// most three texels, each weighted by the fraction of the span it covers (the weights of
// fur::prefilter::MipChain). For even n that is the 2×2 box. One invocation per texel and
// layer.
#extension GL_EXT_control_flow_attributes : require

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, FORMAT) uniform readonly image2DArray src;
layout(set = 0, binding = 1, FORMAT) uniform writeonly image2DArray dst;

// The three texels from `first` along one axis and their weights, for texel x of m over n.
void span(int x, int n, int m, out int first, out vec3 w) {
    float r = float(n) / float(m);
    float a = float(x) * r;
    float b = float(x + 1) * r;
    first = int(floor(a));
    [[unroll]] for (int i = 0; i < 3; ++i) {
        float lo = max(a, float(first + i));
        float hi = min(b, float(first + i + 1));
        w[i] = first + i < n ? max(hi - lo, 0.0) / r : 0.0;
    }
}

void main() {
    ivec3 id = ivec3(gl_GlobalInvocationID);
    ivec3 to = imageSize(dst);
    if (id.x >= to.x || id.y >= to.y || id.z >= to.z) {
        return;
    }
    ivec2 from = imageSize(src).xy;
    int x0, y0;
    vec3 wx, wy;
    span(id.x, from.x, to.x, x0, wx);
    span(id.y, from.y, to.y, y0, wy);
    vec4 sum = vec4(0.0);
    [[unroll]] for (int j = 0; j < 3; ++j) {
        [[unroll]] for (int i = 0; i < 3; ++i) {
            float w = wx[i] * wy[j];
            ivec2 p = min(ivec2(x0 + i, y0 + j), from - 1);
            sum += w * imageLoad(src, ivec3(p, id.z));
        }
    }
    imageStore(dst, id, sum);
}
