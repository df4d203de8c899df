// The fins' view-angle opacity (twin of src/render/fins.rs), shared by the patch's fins
// (shell_fin.vert) and the meshes' (mesh_fin.vert).
#ifndef FURPRT_FIN_GLSL
#define FURPRT_FIN_GLSL

// eye . N of the face p0 p1 p2 (counter-clockwise front); a degenerate face faces the eye.
float face_dot(vec3 e, vec3 p0, vec3 p1, vec3 p2) {
    vec3 n = cross(p1 - p0, p2 - p0);
    float len = length(n);
    return len > 1e-30 ? dot(e, n) / len : 1.0;
}

// 1 at a silhouette (the faces' signs differ), else 1 - min |d| / fade, clamped to [0, 1];
// a boundary edge uses its one face.
float fin_opacity(float d0, float d1, bool boundary, float fade) {
    if (!boundary && d0 * d1 <= 0.0) {
        return 1.0;
    }
    float m = boundary ? abs(d0) : min(abs(d0), abs(d1));
    return fade > 0.0 ? clamp(1.0 - m / fade, 0.0, 1.0) : (m == 0.0 ? 1.0 : 0.0);
}

#endif
