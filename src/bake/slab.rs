//! A fast transmittance: slab propagation (an approximation of eq. 4's march).
//!
//! For one direction `ω` going up (`ω_z > 0`), every ray that starts on the plane between
//! shells crosses one shell with the *same* horizontal offset `o = ω_xy/ω_z · spacing` (in
//! texels), because the volume is a regular, periodic lattice. So the optical path from a point
//! on the bottom plane of shell `s` to the top is
//!
//! `P_s(p) = slab_s(p → p + o) + P_{s+1}(p + o)`,
//!
//! with `slab_s` the exact optical path through shell `s` alone (a 2-D traversal of the
//! shell's texels) and `P_S = 0` at the top. `P_s` is kept at texel centres and `P_{s+1}(p + o)`
//! is read with periodic bilinear interpolation; a voxel centre uses half a slab and the same
//! read. Each direction then costs two one-shell traversals per voxel instead of a march
//! through every shell above it: the naive march's cost grows with the fur's height, this one
//! does not.
//!
//! That interpolation is the only approximation (exact when `o` is a whole number of texels);
//! its effect on the light is measured against the exact march and the ground truth by
//! `furprt accuracy` and by `tests/slab.rs`. Rays longer than `max_ray_length` (near-horizontal)
//! and rays toward a transparent skin from below use the mirror image of the same recursion or,
//! when truncated, the exact march.

use glam::DVec3;

use super::transmittance::{optical_path, MarchDesc, RayEnd};
use crate::fur::DensityVolume;
use crate::scene::Skin;

/// Exact optical path within shell `s` from `start` (texel coordinates, any real values:
/// the tile wraps) along the horizontal segment `offset` (texels), whose world length is
/// `length`.
fn slab(vol: &DensityVolume, s: usize, start: [f64; 2], offset: [f64; 2], length: f64) -> f64 {
    let (w, h) = (vol.width as i64, vol.height as i64);
    let plane = &vol.data[s * vol.width * vol.height..(s + 1) * vol.width * vol.height];
    let mut cell = [start[0].floor() as i64, start[1].floor() as i64];
    // Parameter t ∈ [0, 1] along the segment; next crossing of each axis.
    let mut t_next = [f64::INFINITY; 2];
    let mut t_delta = [f64::INFINITY; 2];
    let mut step = [0i64; 2];
    for a in 0..2 {
        if offset[a] > 0.0 {
            step[a] = 1;
            t_delta[a] = 1.0 / offset[a];
            t_next[a] = (cell[a] as f64 + 1.0 - start[a]) / offset[a];
        } else if offset[a] < 0.0 {
            step[a] = -1;
            t_delta[a] = -1.0 / offset[a];
            t_next[a] = (start[a] - cell[a] as f64) / -offset[a];
        }
    }
    let mut t = 0.0;
    let mut sum = 0.0;
    loop {
        let t_exit = t_next[0].min(t_next[1]).min(1.0);
        let x = cell[0].rem_euclid(w) as usize;
        let y = cell[1].rem_euclid(h) as usize;
        sum += plane[y * vol.width + x] as f64 * (t_exit - t);
        t = t_exit;
        if t >= 1.0 {
            return sum * length;
        }
        let a = if t_next[0] <= t_next[1] { 0 } else { 1 };
        cell[a] += step[a];
        t_next[a] += t_delta[a];
    }
}

/// Periodic bilinear read of a plane of samples at fractional sample index `q`.
fn bilinear(p: &[f64], w: usize, h: usize, q: [f64; 2]) -> f64 {
    let (u, v) = (q[0], q[1]);
    let (i0, j0) = (u.floor(), v.floor());
    let (fu, fv) = (u - i0, v - j0);
    let wrap = |i: f64, n: usize| (i as i64).rem_euclid(n as i64) as usize;
    let (x0, x1) = (wrap(i0, w), wrap(i0 + 1.0, w));
    let (y0, y1) = (wrap(j0, h), wrap(j0 + 1.0, h));
    let a = p[y0 * w + x0] * (1.0 - fu) + p[y0 * w + x1] * fu;
    let b = p[y1 * w + x0] * (1.0 - fu) + p[y1 * w + x1] * fu;
    a * (1.0 - fv) + b * fv
}

/// Transmittance of every voxel toward `dir`, by slab propagation (see the module note).
/// `out` gets `width · height · shells` values indexed like the volume.
pub fn transmittance_all(vol: &DensityVolume, march: &MarchDesc, dir: DVec3, out: &mut [f64]) {
    let (w, h, n) = (vol.width, vol.height, vol.shells);
    let plane = w * h;
    if dir.z < 0.0 && march.skin == Skin::Opaque {
        out.iter_mut().for_each(|t| *t = 0.0);
        return;
    }
    if dir.z == 0.0 {
        exact_all(vol, march, dir, out);
        return;
    }
    // Going down toward a transparent skin is going up in the mirrored volume.
    let up = dir.z > 0.0;
    let shell = |k: usize| if up { k } else { n - 1 - k };
    let dz = dir.z.abs();
    let o = [
        dir.x / dz * vol.shell_spacing / vol.texel_size,
        dir.y / dz * vol.shell_spacing / vol.texel_size,
    ];
    let half = [0.5 * o[0], 0.5 * o[1]];
    let slab_len = vol.shell_spacing / dz;
    // P planes are sampled where the voxel-centre rays cross them: q_xy = (x, y) + ½ + o/2.
    // A voxel then reads the plane above exactly, and only the plane-to-plane step, by o,
    // interpolates (exactly too when o is a whole number of texels).
    let mut above = vec![0.0f64; plane]; // P_{k+1} at q
    let mut here = vec![0.0f64; plane];
    for k in (0..n).rev() {
        let s = shell(k);
        // Height of the voxel centre above the exit plane, as a path length.
        let remaining = (n - k) as f64 * slab_len - 0.5 * slab_len;
        let exact = remaining > march.max_ray_length;
        for y in 0..h {
            for x in 0..w {
                let c = [x as f64 + 0.5, y as f64 + 0.5];
                let q = [c[0] + half[0], c[1] + half[1]];
                let i = y * w + x;
                let path = if exact {
                    match optical_path(vol, march, [x, y, s], dir) {
                        (_, RayEnd::Blocked) => f64::INFINITY,
                        (p, _) => p,
                    }
                } else {
                    slab(vol, s, c, half, 0.5 * slab_len) + above[i]
                };
                out[s * plane + i] = if path == 0.0 {
                    1.0
                } else {
                    (-march.absorption * path).exp()
                };
                here[i] = slab(vol, s, q, o, slab_len)
                    + bilinear(&above, w, h, [x as f64 + o[0], y as f64 + o[1]]);
            }
        }
        std::mem::swap(&mut above, &mut here);
    }
}

fn exact_all(vol: &DensityVolume, march: &MarchDesc, dir: DVec3, out: &mut [f64]) {
    let plane = vol.width * vol.height;
    for (i, t) in out.iter_mut().enumerate() {
        let v = [i % vol.width, (i % plane) / vol.width, i / plane];
        *t = super::transmittance::transmittance(vol, march, v, dir);
    }
}

/// The CPU bake with slab propagation: same output layout as [`super::bake_cpu`].
/// Directions are split into a fixed number of chunks reduced in order, so the result does not
/// depend on the thread count.
pub fn bake_cpu_slab(
    vol: &DensityVolume,
    desc: &super::BakeDesc,
    progress: &(dyn Fn(u64) + Sync),
) -> crate::Result<super::Transfer> {
    use rayon::prelude::*;
    let k = crate::sh::num_coeffs(desc.bands);
    let voxels = vol.voxels();
    super::cpu::check_bake(vol, desc)?;
    let basis = crate::sh::Basis::new(desc.bands);
    let w = crate::sh::directions::weight(desc.directions.len());
    const CHUNKS: usize = 16;
    let per = desc.directions.len().div_ceil(CHUNKS);
    let done = std::sync::atomic::AtomicU64::new(0);
    let partials: Vec<Vec<f64>> = desc
        .directions
        .par_chunks(per.max(1))
        .map(|dirs| {
            let mut acc = vec![0.0f64; voxels * k];
            let mut tr = vec![0.0f64; voxels];
            let mut y = vec![0.0f64; k];
            for d in dirs {
                transmittance_all(vol, &desc.march, *d, &mut tr);
                basis.eval(*d, &mut y);
                y.iter_mut().for_each(|v| *v *= w);
                for (v, t) in tr.iter().enumerate() {
                    if *t != 0.0 {
                        for (a, yi) in acc[v * k..(v + 1) * k].iter_mut().zip(&y) {
                            *a += t * yi;
                        }
                    }
                }
                let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                progress(n * voxels as u64 / desc.directions.len().max(1) as u64);
            }
            acc
        })
        .collect();
    let mut data = vec![0.0f64; voxels * k];
    for p in partials {
        for (a, b) in data.iter_mut().zip(p) {
            *a += b;
        }
    }
    Ok(super::Transfer {
        width: vol.width,
        height: vol.height,
        shells: vol.shells,
        bands: desc.bands,
        data,
    })
}
