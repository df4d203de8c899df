//! The CPU bake by sweep: shells in order, each voxel walking its direction's pattern and
//! reading the shell it reaches (`bake::sweep` has the method; this is its reference).

use glam::DVec3;
use rayon::prelude::*;

use crate::bake::check::{check_bake, check_patterns};
use crate::bake::desc::BakeDesc;
use crate::bake::sweep::{Lattice, Pattern, Piece, Walk, DEPTH_CAP};
use crate::bake::transmittance::MarchDesc;
use crate::error::Result;
use crate::fur::DensityVolume;
use crate::scene::Skin;
use crate::sh::{self, Basis};
use crate::transfer::Transfer;

/// The four voxel centres around `(x, y) + o` (texels) in a periodic `w × h` plane,
/// `(x0, y0), (x1, y0), (x0, y1), (x1, y1)`, and the fractional offsets `(fu, fv)`.
fn corners(q: &[f64], w: usize, h: usize, x: usize, y: usize, o: [f64; 2]) -> ([f64; 4], f64, f64) {
    let (u, v) = (x as f64 + o[0], y as f64 + o[1]);
    let (u0, v0) = (u.floor(), v.floor());
    let wrap = |i: f64, n: usize| (i as i64).rem_euclid(n as i64) as usize;
    let (x0, x1) = (wrap(u0, w), wrap(u0 + 1.0, w));
    let (y0, y1) = (wrap(v0, h), wrap(v0 + 1.0, h));
    let c = [
        q[y0 * w + x0],
        q[y0 * w + x1],
        q[y1 * w + x0],
        q[y1 * w + x1],
    ];
    (c, u - u0, v - v0)
}

/// Periodic bilinear read of a `w × h` plane of voxel-centre values at `(x, y) + o` (texels).
fn bilinear(q: &[f64], w: usize, h: usize, x: usize, y: usize, o: [f64; 2]) -> f64 {
    let (c, fu, fv) = corners(q, w, h, x, y, o);
    // a + f·(b − a): exactly a where a = b (an unshadowed neighbourhood stays exactly 1).
    let lerp = |a: f64, b: f64, f: f64| a + f * (b - a);
    lerp(lerp(c[0], c[1], fu), lerp(c[2], c[3], fu), fv)
}

/// Optical depth `τ` at `(x, y) + o` (texels) of a periodic `w × h` plane of voxel-centre
/// depths: the depth whose transmittance is the **bilinear interpolation of the
/// transmittances** `e^{−τ}` of the four centres around it (the same read as [`bilinear`] on
/// transmittances), computed relative to the least depth among the centres with weight, so
/// it neither underflows nor loses the small differences of deep voxels. A whole-texel `o`
/// reads one centre exactly.
fn read_depth(q: &[f64], w: usize, h: usize, x: usize, y: usize, o: [f64; 2]) -> f64 {
    let (c, fu, fv) = corners(q, w, h, x, y, o);
    if fu == 0.0 && fv == 0.0 {
        return c[0];
    }
    let has = [true, fu > 0.0, fv > 0.0, fu > 0.0 && fv > 0.0];
    let least = c
        .iter()
        .zip(has)
        .filter(|(_, h)| *h)
        .fold(f64::INFINITY, |m, (v, _)| m.min(*v));
    // Only corners with weight are used: one without may lie far below `least`.
    let e = |i: usize| (least - c[i]).exp();
    // a + f·(b − a): exactly a where a = b (an unshadowed neighbourhood stays exactly 0).
    let row = |i: usize| {
        if fu > 0.0 {
            e(i) + fu * (e(i + 1) - e(i))
        } else {
            e(i)
        }
    };
    let mut t = row(0);
    if fv > 0.0 {
        t += fv * (row(2) - t);
    }
    least - t.ln()
}

/// Transmittance of every voxel toward `dir` by the sweep walking as `walk` says. `out` gets
/// `width · height · shells` values indexed like the volume.
pub fn transmittance_all(
    vol: &DensityVolume,
    march: &MarchDesc,
    walk: Walk,
    dir: DVec3,
    out: &mut [f64],
) {
    let (w, h, n) = (vol.width, vol.height, vol.shells);
    let Some(p) = Pattern::new(&Lattice::of(vol, walk), march, dir) else {
        out.iter_mut().for_each(|t| *t = 0.0);
        return;
    };
    let plane = w * h;
    // The ring the GPU keeps, here whole: per voxel centre the transmittance to the top (or
    // the transparent bottom), which is then `out` itself, or, for a direction with a
    // truncation window, the optical depth (absorption included), whose difference the window
    // takes, in a volume of its own.
    let depth = p.window.is_some();
    let mut depths = vec![0.0f64; if depth { vol.voxels() } else { 0 }];
    let path = |pieces: &[Piece], s: usize, x: usize, y: usize| {
        let mut path = 0.0;
        for q in pieces {
            // Past the exit face the ray meets no fur.
            let Some(z) = p.step(s, q.ds, n) else { break };
            let xx = (x as i64 + q.dx).rem_euclid(w as i64) as usize;
            let yy = (y as i64 + q.dy).rem_euclid(h as i64) as usize;
            path += vol.data[z * plane + yy * w + xx] as f64 * q.len;
        }
        path
    };
    let transmittance = |path: f64| {
        if path == 0.0 {
            1.0
        } else {
            (-march.absorption * path).exp()
        }
    };
    for s in p.order(n) {
        // The shells read are done already (they lie `stride` and the window's shells back
        // in sweep order).
        let read = p.step(s, p.stride, n).filter(|_| p.recurse);
        let window = p
            .window
            .as_ref()
            .and_then(|win| p.step(s, win.shells, n).map(|r| (win, r)));
        // Each shell's transmittances: into the ring itself, or beside the depths.
        let (ring, outs) = if depth {
            (&mut depths[..], Some(&mut out[s * plane..(s + 1) * plane]))
        } else {
            (&mut out[..], None)
        };
        let (done, cur) = if p.up {
            let (lo, hi) = ring.split_at_mut((s + 1) * plane);
            (hi as &[f64], &mut lo[s * plane..])
        } else {
            let (lo, hi) = ring.split_at_mut(s * plane);
            (lo as &[f64], &mut hi[..plane])
        };
        // `done` holds the shells past s in sweep order; `at(r)` is shell r's plane in it.
        let at = |r: usize| {
            let i = if p.up { r - s - 1 } else { r };
            &done[i * plane..(i + 1) * plane]
        };
        let out_rows: Vec<Option<&mut [f64]>> = match outs {
            Some(o) => o.chunks_mut(w).map(Some).collect(),
            None => (0..h).map(|_| None).collect(),
        };
        cur.par_chunks_mut(w)
            .zip(out_rows)
            .enumerate()
            .for_each(|(y, (row, mut trow))| {
                for (x, v) in row.iter_mut().enumerate() {
                    let own = path(&p.pieces, s, x, y);
                    if !depth {
                        *v = transmittance(own);
                        if let Some(r) = read {
                            *v *= bilinear(at(r), w, h, x, y, p.offset);
                        }
                        continue;
                    }
                    *v = (march.absorption * own).min(DEPTH_CAP);
                    if let Some(r) = read {
                        *v += read_depth(at(r), w, h, x, y, p.offset);
                    }
                    // Where the march stops the ray inside the volume: the depth of the J
                    // strides (to the top, less the same from J strides on) and the tail.
                    let mut seen = *v;
                    if let Some((win, r)) = window {
                        seen -= read_depth(at(r), w, h, x, y, win.offset);
                        seen = seen.max(0.0) + march.absorption * path(&win.tail, s, x, y);
                    }
                    if let Some(t) = trow.as_deref_mut() {
                        t[x] = if seen == 0.0 { 1.0 } else { (-seen).exp() };
                    }
                }
            });
    }
}

/// The CPU bake by sweep: same output layout as [`super::bake_cpu`]. Each voxel sums its
/// directions in order, so the bits do not depend on the thread count.
pub fn bake_cpu_sweep(
    vol: &DensityVolume,
    desc: &BakeDesc,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Transfer> {
    check_bake(vol, desc)?;
    check_patterns(vol, desc)?;
    let k = sh::num_coeffs(desc.bands);
    let voxels = vol.voxels();
    let basis = Basis::new(desc.bands);
    let w = sh::directions::weight(desc.directions.len());
    let mut data = vec![0.0f64; voxels * k];
    let mut tr = vec![0.0f64; voxels];
    let mut y = vec![0.0f64; k];
    let n = desc.directions.len().max(1) as u64;
    for (i, d) in desc.directions.iter().enumerate() {
        progress((i as u64 + 1) * voxels as u64 / n);
        if desc.march.skin == Skin::Opaque && d.z < 0.0 {
            continue; // blocked: T = 0 adds nothing
        }
        transmittance_all(vol, &desc.march, desc.walk(), *d, &mut tr);
        basis.eval(*d, &mut y);
        y.iter_mut().for_each(|v| *v *= w);
        data.par_chunks_mut(k * 256)
            .zip(tr.par_chunks(256))
            .for_each(|(acc, t)| {
                for (a, t) in acc.chunks_exact_mut(k).zip(t) {
                    if *t != 0.0 {
                        for (ai, yi) in a.iter_mut().zip(&y) {
                            *ai += t * yi;
                        }
                    }
                }
            });
    }
    Ok(Transfer {
        width: vol.width,
        height: vol.height,
        shells: vol.shells,
        bands: desc.bands,
        data,
    })
}
