//! Per-shell band counts: a transfer stored with `b_s ≤ B` bands in shell `s` instead of `B`
//! everywhere, so each shell keeps `ceil(b_s²/4)` texture layers instead of `ceil(B²/4)`
//! ([docs/compression.md], "Per-shell counts").
//!
//! **Layout** (the texture-array contract beside [`super::TransferLayout`]): shell `s`'s layers
//! follow shell `s − 1`'s, from layer `offset(s) = Σ_{t<s} ceil(b_t²/4)`; coefficient `i < b_s²`
//! of shell `s` is in layer `offset(s) + i/4`, channel `i % 4`; the channels past `b_s²` in the
//! shell's last layer are 0, so a shader dots whole layers. The shaders read the per-shell
//! `(first layer, layers)` from a table ([`ShellBands::table`], `transfer_layout.glsl`).
//!
//! **Choice** ([`ShellBands::choose`]): for the scene's environment `e`, each shell's light with
//! `b` bands is `L_v(b) = Σ_{i<b²} e_i t_vi`; shell `s`'s error at `b` is
//! `E_s(b) = Σ_v (L_v(b) − L_v(B))²`, against the bake's own full bands (no ground truth). For
//! each Lagrange multiplier `λ` of a fixed geometric sweep every shell takes the `b`
//! minimising `E_s(b)/D + λ · layers(b)` (`D = Σ_v L_v(B)²`); of the choices whose whole-volume
//! relative RMSE `sqrt(Σ_s E_s(b_s) / D)` is within the tolerance, the one with the fewest
//! layers is kept (ties: the smaller error). `λ → 0` keeps every band, so a choice always
//! exists. Deterministic: no randomness, shells in order.
//!
//! [docs/compression.md]: ../../docs/compression.md

use super::{Transfer, CHANNELS};
use crate::error::{Error, Result};
use crate::scene::Storage;

/// Band counts per shell, at most the transfer's `bands`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ShellBands {
    /// `B`: the transfer's bands (the most any shell keeps).
    pub bands: usize,
    /// `b_s` per shell, `1 ..= B`.
    pub per_shell: Vec<usize>,
}

/// Layers of `b` bands: `ceil(b²/4)` ([`super::layers_per_shell`]).
fn layers_of(b: usize) -> usize {
    super::layers_per_shell(b * b)
}

impl ShellBands {
    /// Every shell at `bands`.
    pub fn uniform(shells: usize, bands: usize) -> ShellBands {
        ShellBands {
            bands,
            per_shell: vec![bands; shells],
        }
    }

    /// Checks the counts against a transfer of `shells` shells and `bands` bands.
    pub fn check(&self, shells: usize, bands: usize) -> Result<()> {
        let bad = self.bands != bands
            || self.per_shell.len() != shells
            || self.per_shell.iter().any(|&b| b == 0 || b > bands);
        if bad {
            return Err(Error::Argument {
                field: "ShellBands",
                value: format!(
                    "{} shells of 1 ..= {} bands, {:?}",
                    self.per_shell.len(),
                    self.bands,
                    self.per_shell.iter().max()
                ),
                allowed: format!("{shells} shells, each 1 ..= {bands} bands"),
            });
        }
        Ok(())
    }

    /// The fewest layers whose light under `e` (the transfer's `B²` coefficients) stays within
    /// `tolerance` relative RMSE of the full bands' light (module note). `tolerance = 0` keeps
    /// every band.
    pub fn choose(t: &Transfer, e: &[f64], tolerance: f64) -> ShellBands {
        let plane = t.width * t.height;
        // err[s][b - 1] = E_s(b); den = D.
        let mut den = 0.0;
        let err: Vec<Vec<f64>> = (0..t.shells)
            .map(|s| {
                let mut by_b = vec![0.0; t.bands];
                for p in 0..plane {
                    let tv = t.voxel(s * plane + p);
                    let partial: Vec<f64> = (1..=t.bands)
                        .map(|b| tv[..b * b].iter().zip(e).map(|(x, y)| x * y).sum())
                        .collect();
                    let full = partial[t.bands - 1];
                    den += full * full;
                    for (acc, l) in by_b.iter_mut().zip(&partial) {
                        *acc += (l - full).powi(2);
                    }
                }
                by_b
            })
            .collect();
        let uniform = ShellBands::uniform(t.shells, t.bands);
        if tolerance <= 0.0 || den <= 0.0 || !den.is_finite() {
            return uniform;
        }
        let mut best = (uniform.total_layers(), 0.0, uniform.per_shell.clone());
        let mut lambda = 1e-12;
        while lambda < 1e6 {
            let pick: Vec<usize> = err
                .iter()
                .map(|r| {
                    let f = |b: usize| r[b - 1] / den + lambda * layers_of(b) as f64;
                    (1..=t.bands)
                        .min_by(|&a, &b| f(a).total_cmp(&f(b)))
                        .unwrap_or(t.bands)
                })
                .collect();
            let e2: f64 = pick.iter().zip(&err).map(|(&b, r)| r[b - 1]).sum();
            let rel = (e2 / den).sqrt();
            let layers: usize = pick.iter().map(|&b| layers_of(b)).sum();
            if rel <= tolerance && (layers, rel) < (best.0, best.1) {
                best = (layers, rel, pick);
            }
            lambda *= 1.25;
        }
        ShellBands {
            bands: t.bands,
            per_shell: best.2,
        }
    }

    /// Coefficients shell `s` keeps: `b_s²`.
    pub fn coeffs(&self, s: usize) -> usize {
        self.per_shell[s] * self.per_shell[s]
    }

    /// Layers of shell `s`: `ceil(b_s²/4)`.
    pub fn layers(&self, s: usize) -> usize {
        layers_of(self.per_shell[s])
    }

    /// The first layer of shell `s`.
    pub fn offset(&self, s: usize) -> usize {
        self.per_shell[..s].iter().map(|&b| layers_of(b)).sum()
    }

    /// Layers of the whole array.
    pub fn total_layers(&self) -> usize {
        self.per_shell.iter().map(|&b| layers_of(b)).sum()
    }

    /// Whether every shell keeps every band (the plain layout).
    pub fn is_uniform(&self) -> bool {
        self.per_shell.iter().all(|&b| b == self.bands)
    }

    /// Stored values per voxel, whole layers: `4 · total_layers / shells`.
    pub fn values_per_voxel(&self) -> f64 {
        (CHANNELS * self.total_layers()) as f64 / self.per_shell.len().max(1) as f64
    }

    /// Per shell `(first layer, layers)`, the shaders' table (`transfer_layout.glsl`).
    pub fn table(&self) -> Vec<[u32; 2]> {
        let mut first = 0;
        self.per_shell
            .iter()
            .map(|&b| {
                let row = [first as u32, layers_of(b) as u32];
                first += layers_of(b);
                row
            })
            .collect()
    }

    /// `t` with the coefficients past each shell's `b_s²` set to 0 (what the layout stores,
    /// in the plain layout: the CPU reference of what is drawn).
    pub fn truncate(&self, t: &Transfer) -> Transfer {
        let (k, plane) = (t.num_coeffs(), t.width * t.height);
        let mut out = t.clone();
        for (v, tv) in out.data.chunks_exact_mut(k).enumerate() {
            tv[self.coeffs(v / plane)..].fill(0.0);
        }
        out
    }

    /// Packs `t` into the layout's bytes (layer after layer, little-endian, `storage`'s
    /// precision; f16 rounds to nearest even).
    pub fn pack(&self, t: &Transfer, storage: Storage) -> Vec<u8> {
        let (k, plane) = (t.num_coeffs(), t.width * t.height);
        let texel = super::texel_bytes(storage) as usize;
        let mut out = vec![0u8; plane * self.total_layers() * texel];
        for s in 0..t.shells {
            let first = self.offset(s);
            for p in 0..plane {
                let tv = &t.data[(s * plane + p) * k..][..k];
                for (i, &x) in tv[..self.coeffs(s)].iter().enumerate() {
                    let layer = first + i / CHANNELS;
                    let idx = (layer * plane + p) * CHANNELS + i % CHANNELS;
                    let v = x as f32;
                    match storage {
                        Storage::F16 => out[idx * 2..idx * 2 + 2]
                            .copy_from_slice(&half::f16::from_f32(v).to_le_bytes()),
                        Storage::F32 => out[idx * 4..idx * 4 + 4].copy_from_slice(&v.to_le_bytes()),
                    }
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn transfer(shells: usize, bands: usize, f: impl Fn(usize, usize) -> f64) -> Transfer {
        let k = bands * bands;
        let plane = 4;
        let data = (0..shells * plane * k)
            .map(|x| f(x / (plane * k), x % k))
            .collect();
        Transfer {
            width: 2,
            height: 2,
            shells,
            bands,
            data,
        }
    }

    /// The layout: shells follow one another, each its own layer count; every kept
    /// coefficient lands where the layout says and every other channel is 0.
    #[test]
    fn the_layout_packs_each_shell_after_the_last() {
        let t = transfer(3, 3, |s, i| (100 * s + i + 1) as f64);
        let sb = ShellBands {
            bands: 3,
            per_shell: vec![3, 1, 2],
        };
        assert_eq!(sb.table(), vec![[0, 3], [3, 1], [4, 1]]);
        assert_eq!(sb.total_layers(), 5);
        let bytes = sb.pack(&t, Storage::F32);
        let at = |layer: usize, p: usize, c: usize| {
            let idx = ((layer * 4 + p) * 4 + c) * 4;
            f32::from_le_bytes(bytes[idx..idx + 4].try_into().unwrap())
        };
        for p in 0..4 {
            for i in 0..9 {
                assert_eq!(at(i / 4, p, i % 4), (i + 1) as f32);
            }
            assert_eq!([at(2, p, 1), at(2, p, 2), at(2, p, 3)], [0.0; 3]);
            assert_eq!(at(3, p, 0), 101.0);
            assert_eq!([at(3, p, 1), at(3, p, 2), at(3, p, 3)], [0.0; 3]);
            assert_eq!(
                (0..4).map(|i| at(4, p, i)).collect::<Vec<_>>(),
                vec![201.0, 202.0, 203.0, 204.0]
            );
        }
        let r = sb.truncate(&t);
        assert_eq!(r.voxel(4)[..1], [101.0]);
        assert!(r.voxel(4)[1..].iter().all(|x| *x == 0.0));
        assert_eq!(r.voxel(8)[..4], [201.0, 202.0, 203.0, 204.0]);
    }

    /// The choice keeps the tolerance: the truncated transfer's light is within it of the full
    /// light; a shell whose higher bands are empty drops them at any tolerance; tolerance 0
    /// keeps every band; a larger tolerance never keeps more layers.
    #[test]
    fn the_choice_meets_its_tolerance_with_the_fewest_layers() {
        // Shell 0: only band 0; shells 1, 2: energy falling with the coefficient.
        let t = transfer(3, 4, |s, i| {
            if s == 0 {
                if i == 0 {
                    2.0
                } else {
                    0.0
                }
            } else {
                1.0 / (1.0 + i as f64).powi(2) * (s as f64)
            }
        });
        let e: Vec<f64> = (0..16).map(|i| 1.0 / (1.0 + i as f64)).collect();
        let full = t.light(&e);
        let rel = |sb: &ShellBands| {
            let l = sb.truncate(&t).light(&e);
            let num: f64 = l.iter().zip(&full).map(|(a, b)| (a - b).powi(2)).sum();
            let den: f64 = full.iter().map(|b| b * b).sum();
            (num / den).sqrt()
        };
        assert!(ShellBands::choose(&t, &e, 0.0).is_uniform());
        let mut last = usize::MAX;
        for tol in [1e-4, 1e-3, 1e-2, 5e-2, 0.2] {
            let sb = ShellBands::choose(&t, &e, tol);
            sb.check(3, 4).unwrap();
            assert!(rel(&sb) <= tol, "{tol}: {}", rel(&sb));
            assert_eq!(sb.per_shell[0], 1, "{tol}: {sb:?}");
            assert!(sb.total_layers() <= last);
            last = sb.total_layers();
        }
        assert!(last < ShellBands::uniform(3, 4).total_layers());
    }
}
