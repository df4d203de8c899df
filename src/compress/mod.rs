//! Clustered principal components of the transfer (Sloan, Hall, Hart and Snyder, "Clustered
//! Principal Components for Precomputed Radiance Transfer", SIGGRAPH 2003): the CPU reference
//! of the compression after the bake (docs/compression.md).
//!
//! # The method
//! The `K`-vectors `t_v` of all voxels are split into `C` clusters by k-means (seeded
//! k-means++ starts, then Lloyd's iterations); each cluster `c` keeps its mean `m_c` and the `M`
//! leading eigenvectors `b_c1 … b_cM` of its covariance (principal components, unit length).
//! A voxel stores its cluster id and `M` weights `w_vj = b_cj · (t_v − m_c)`, and is
//! reconstructed as
//!
//! `t̃_v = m_c + Σ_j w_vj b_cj`.
//!
//! The light of an environment `e` is then `t̃_v · e = m_c·e + Σ_j w_vj (b_cj·e)`: per frame
//! `C (M + 1)` dot products of length `K` (the cluster table against `e`), per voxel `M + 1`
//! multiply-adds instead of `K` ([`Compressed::light`]).
//!
//! Optionally (`CpcaDesc::refine`) Sloan's iterative CPCA follows: every voxel moves to the
//! cluster whose mean and basis reconstruct it best, and the clusters are fitted again; the
//! total reconstruction error never rises.
//!
//! With `C = 1` and `M = K` the basis is complete and the reconstruction exact; the error falls
//! as `M` grows (each added component removes its eigenvalue's share of the cluster's
//! variance).
//!
//! # Determinism
//! The starts come from [`crate::rng::Rng`] with the descriptor's seed; assignment runs in
//! parallel but each voxel's choice is its own (ties to the lower id), and every sum runs in
//! voxel order on one thread, so the result is the same bytes on any thread count.

use nalgebra::{DMatrix, SymmetricEigen};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::rng::Rng;
use crate::transfer::Transfer;

/// What [`compress`] is asked for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CpcaDesc {
    /// `C`, at least 1.
    pub clusters: usize,
    /// `M` weights per voxel, `0 ..= K`.
    pub weights: usize,
    /// Lloyd's iterations at most (they stop early once no voxel changes cluster).
    pub iterations: usize,
    /// Rounds of Sloan's iterative CPCA after k-means then PCA (0: none): every voxel moves to
    /// the cluster whose mean and basis reconstruct it best, and each cluster's mean and basis
    /// are fitted again; they stop early once no voxel moves.
    pub refine: usize,
    pub seed: u64,
}

/// A transfer in clustered-PCA form.
#[derive(Clone, Debug, PartialEq)]
pub struct Compressed {
    pub width: usize,
    pub height: usize,
    pub shells: usize,
    pub bands: usize,
    pub clusters: usize,
    pub weights: usize,
    /// Per cluster its mean and `M` unit basis vectors.
    pub table: ClusterTable,
    /// Per voxel (in [`crate::fur::DensityVolume::index`] order) its cluster.
    pub ids: Vec<u32>,
    /// Per voxel its `M` weights.
    pub w: Vec<f64>,
}

/// The clusters' means and bases: per cluster `(M + 1)·K` values, the mean and then the `M`
/// unit basis vectors. What a renderer keeps to project each frame's environment.
#[derive(Clone, Debug, PartialEq)]
pub struct ClusterTable {
    pub clusters: usize,
    pub weights: usize,
    /// `K`.
    pub coeffs: usize,
    pub data: Vec<f64>,
}

impl ClusterTable {
    /// Cluster `c`'s mean (`j = 0`) or basis vector `j` (`1 ..= M`).
    pub fn row(&self, c: usize, j: usize) -> &[f64] {
        let k = self.coeffs;
        let at = (c * (self.weights + 1) + j) * k;
        &self.data[at..at + k]
    }

    /// vec4s per cluster in [`ClusterTable::projections`]: `ceil((M + 1)/4)`.
    pub fn vec4s(&self) -> usize {
        (self.weights + 1).div_ceil(4)
    }

    /// The table against coefficients `e`: per cluster its `M + 1` projections
    /// `(m_c·e, b_c1·e, …)`, padded with zeros to whole vec4s, cluster after cluster. The
    /// shaders dot them with the stored vec4s, the id's slot counting 1.
    pub fn projections(&self, e: &[f64]) -> Vec<f32> {
        let per = self.vec4s() * 4;
        let mut out = vec![0.0f32; self.clusters * per];
        for c in 0..self.clusters {
            for j in 0..=self.weights {
                let p: f64 = self.row(c, j).iter().zip(e).map(|(x, y)| x * y).sum();
                out[c * per + j] = p as f32;
            }
        }
        out
    }
}

impl CpcaDesc {
    /// A scene's `[compress]`, or `None` when it asks for none (20 iterations at most, the
    /// scene's seed).
    pub fn from_scene(scene: &crate::scene::Scene) -> Option<CpcaDesc> {
        let c = &scene.compress;
        (c.method == crate::scene::CompressMethod::Cpca).then_some(CpcaDesc {
            clusters: c.clusters as usize,
            weights: c.weights as usize,
            iterations: 20,
            refine: 0,
            seed: scene.seed,
        })
    }
}

impl Compressed {
    /// `K = bands²`.
    pub fn num_coeffs(&self) -> usize {
        self.bands * self.bands
    }

    /// Values stored per voxel: its `M` weights and its cluster id.
    pub fn values_per_voxel(&self) -> usize {
        self.weights + 1
    }

    /// The stored form, `M + 1` values per voxel in voxel order: the cluster id, then the `M`
    /// weights (the texture array's "coefficients", `transfer::TransferLayout` with
    /// `coeffs = M + 1`).
    pub fn stored(&self) -> Vec<f64> {
        let m = self.weights;
        let mut out = Vec::with_capacity(self.ids.len() * (m + 1));
        for (v, id) in self.ids.iter().enumerate() {
            out.push(*id as f64);
            out.extend_from_slice(&self.w[v * m..(v + 1) * m]);
        }
        out
    }

    /// The reconstructed transfer `m_c + Σ_j w_j b_cj` of every voxel.
    pub fn reconstruct(&self) -> Transfer {
        let (k, m) = (self.num_coeffs(), self.weights);
        let mut data = vec![0.0; self.ids.len() * k];
        data.par_chunks_mut(k).enumerate().for_each(|(v, out)| {
            let c = self.ids[v] as usize;
            out.copy_from_slice(self.table.row(c, 0));
            for j in 0..m {
                let w = self.w[v * m + j];
                for (o, b) in out.iter_mut().zip(self.table.row(c, j + 1)) {
                    *o += w * b;
                }
            }
        });
        Transfer {
            width: self.width,
            height: self.height,
            shells: self.shells,
            bands: self.bands,
            data,
        }
    }

    /// The light `Σ_i e_i t̃_i` of every voxel for coefficients `e` (`K` of them): per cluster
    /// its `M + 1` projections, per voxel `M + 1` multiply-adds.
    pub fn light(&self, e: &[f64]) -> Vec<f64> {
        let m = self.weights;
        let dot = |a: &[f64]| a.iter().zip(e).map(|(x, y)| x * y).sum::<f64>();
        let proj: Vec<f64> = (0..self.clusters)
            .flat_map(|c| (0..=m).map(move |j| (c, j)))
            .map(|(c, j)| dot(self.table.row(c, j)))
            .collect();
        (0..self.ids.len())
            .map(|v| {
                let p = &proj[self.ids[v] as usize * (m + 1)..][..m + 1];
                p[0] + (0..m).map(|j| self.w[v * m + j] * p[j + 1]).sum::<f64>()
            })
            .collect()
    }
}

/// Checks `desc` against `t`: `C ≥ 1`, `M ≤ K`, ids that fit a `u32`.
fn check(t: &Transfer, desc: &CpcaDesc) -> Result<()> {
    let k = t.num_coeffs();
    if desc.clusters == 0 || desc.clusters > u32::MAX as usize {
        return Err(Error::Argument {
            field: "bake.clusters",
            value: desc.clusters.to_string(),
            allowed: format!("1 ..= {}", u32::MAX),
        });
    }
    if desc.weights > k {
        return Err(Error::Argument {
            field: "bake.weights",
            value: desc.weights.to_string(),
            allowed: format!("0 ..= {k} (the transfer's coefficients)"),
        });
    }
    Ok(())
}

/// Squared distance of two `K`-vectors.
fn dist2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// The nearest of `centres` (`C·K` values) to `x`; ties to the lower id.
fn nearest(x: &[f64], centres: &[f64], k: usize) -> usize {
    let mut best = (f64::INFINITY, 0);
    for (c, centre) in centres.chunks_exact(k).enumerate() {
        let d = dist2(x, centre);
        if d < best.0 {
            best = (d, c);
        }
    }
    best.1
}

/// k-means++ starts: the first voxel drawn uniformly, each next one with probability
/// proportional to its squared distance from the nearest start so far. With fewer distinct
/// vectors than clusters the remaining starts repeat the first one (their clusters stay
/// empty and keep a zero basis).
fn starts(t: &Transfer, c: usize, rng: &mut Rng) -> Vec<f64> {
    let k = t.num_coeffs();
    let n = t.data.len() / k;
    let voxel = |v: usize| &t.data[v * k..(v + 1) * k];
    let first = ((rng.unit() * n as f64) as usize).min(n - 1);
    let mut centres = voxel(first).to_vec();
    let mut d2: Vec<f64> = (0..n).map(|v| dist2(voxel(v), voxel(first))).collect();
    for _ in 1..c {
        let total: f64 = d2.iter().sum();
        let pick = if total > 0.0 {
            let mut r = rng.unit() * total;
            let mut pick = n - 1;
            for (v, d) in d2.iter().enumerate() {
                if r < *d {
                    pick = v;
                    break;
                }
                r -= d;
            }
            pick
        } else {
            first
        };
        centres.extend_from_slice(voxel(pick));
        let p = voxel(pick).to_vec();
        for (v, d) in d2.iter_mut().enumerate() {
            *d = d.min(dist2(voxel(v), &p));
        }
    }
    centres
}

/// Each cluster's mean (from `means`) and the `M` leading eigenvectors of its members'
/// covariance, into `table`; an empty cluster gets its mean and a zero basis.
fn fit(voxels: &[&[f64]], ids: &[usize], means: &[f64], table: &mut ClusterTable) {
    let (c, k, m) = (table.clusters, table.coeffs, table.weights);
    table.data.fill(0.0);
    let mut members = vec![vec![]; c];
    for (v, &id) in ids.iter().enumerate() {
        members[id].push(v);
    }
    for (id, list) in members.iter().enumerate() {
        let mean = &means[id * k..(id + 1) * k];
        let base = id * (m + 1) * k;
        table.data[base..base + k].copy_from_slice(mean);
        if list.is_empty() || m == 0 {
            continue;
        }
        let mut cov = DMatrix::<f64>::zeros(k, k);
        for &v in list {
            let d: Vec<f64> = voxels[v].iter().zip(mean).map(|(x, y)| x - y).collect();
            for a in 0..k {
                for b in a..k {
                    cov[(a, b)] += d[a] * d[b];
                }
            }
        }
        for a in 0..k {
            for b in 0..a {
                cov[(a, b)] = cov[(b, a)];
            }
        }
        let eig = SymmetricEigen::new(cov);
        let mut order: Vec<usize> = (0..k).collect();
        // Largest eigenvalue first; equal ones by index, for a fixed order.
        order.sort_by(|a, b| {
            eig.eigenvalues[*b]
                .total_cmp(&eig.eigenvalues[*a])
                .then(a.cmp(b))
        });
        for (j, &e) in order.iter().take(m).enumerate() {
            let col = eig.eigenvectors.column(e);
            // A fixed sign: the largest component positive.
            let lead = (0..k)
                .max_by(|a, b| col[*a].abs().total_cmp(&col[*b].abs()).then(b.cmp(a)))
                .unwrap_or(0);
            let sign = if col[lead] < 0.0 { -1.0 } else { 1.0 };
            let row = &mut table.data[base + (j + 1) * k..base + (j + 2) * k];
            for (r, x) in row.iter_mut().zip(col.iter()) {
                *r = sign * x;
            }
        }
    }
}

/// Each cluster's mean over its members, summed in voxel order; an empty cluster keeps its
/// row of `means`.
fn update_means(voxels: &[&[f64]], ids: &[usize], means: &mut [f64], c: usize, k: usize) {
    let mut sums = vec![0.0; c * k];
    let mut counts = vec![0usize; c];
    for (x, &id) in voxels.iter().zip(ids) {
        counts[id] += 1;
        for (s, v) in sums[id * k..(id + 1) * k].iter_mut().zip(x.iter()) {
            *s += v;
        }
    }
    for (id, count) in counts.iter().enumerate() {
        if *count > 0 {
            for i in 0..k {
                means[id * k + i] = sums[id * k + i] / *count as f64;
            }
        }
    }
}

/// The cluster whose mean and basis reconstruct `x` best: the least residual
/// `|x − m|² − Σ_j (b_j · (x − m))²`; ties to the lower id.
fn best_subspace(x: &[f64], table: &ClusterTable) -> usize {
    let mut best = (f64::INFINITY, 0);
    for c in 0..table.clusters {
        let d: Vec<f64> = x.iter().zip(table.row(c, 0)).map(|(a, b)| a - b).collect();
        let mut r: f64 = d.iter().map(|v| v * v).sum();
        for j in 1..=table.weights {
            let p: f64 = d.iter().zip(table.row(c, j)).map(|(a, b)| a * b).sum();
            r -= p * p;
        }
        if r < best.0 {
            best = (r, c);
        }
    }
    best.1
}

/// Compresses `t` into `desc.clusters` clusters of `desc.weights` principal components.
pub fn compress(t: &Transfer, desc: &CpcaDesc) -> Result<Compressed> {
    check(t, desc)?;
    let (k, m, c) = (t.num_coeffs(), desc.weights, desc.clusters);
    let n = t.data.len() / k.max(1);
    let mut out = Compressed {
        width: t.width,
        height: t.height,
        shells: t.shells,
        bands: t.bands,
        clusters: c,
        weights: m,
        table: ClusterTable {
            clusters: c,
            weights: m,
            coeffs: k,
            data: vec![0.0; c * (m + 1) * k],
        },
        ids: vec![0; n],
        w: vec![0.0; n * m],
    };
    if n == 0 || k == 0 {
        return Ok(out);
    }
    let voxels: Vec<&[f64]> = t.data.chunks_exact(k).collect();
    let mut rng = Rng::new(desc.seed, 0x63_70_63_61); // "cpca"
    let mut centres = starts(t, c, &mut rng);
    let mut ids: Vec<usize> = vec![usize::MAX; n];
    for _ in 0..desc.iterations.max(1) {
        let next: Vec<usize> = voxels.par_iter().map(|x| nearest(x, &centres, k)).collect();
        let changed = next != ids;
        ids = next;
        update_means(&voxels, &ids, &mut centres, c, k);
        if !changed {
            break;
        }
    }
    fit(&voxels, &ids, &centres, &mut out.table);
    for _ in 0..desc.refine {
        let table = &out.table;
        let next: Vec<usize> = voxels.par_iter().map(|x| best_subspace(x, table)).collect();
        if next == ids {
            break;
        }
        ids = next;
        update_means(&voxels, &ids, &mut centres, c, k);
        fit(&voxels, &ids, &centres, &mut out.table);
    }
    // Every member's weights.
    for (v, &id) in ids.iter().enumerate() {
        out.ids[v] = id as u32;
        let mean = out.table.row(id, 0).to_vec();
        for j in 0..m {
            let b = out.table.row(id, j + 1);
            out.w[v * m + j] = voxels[v]
                .iter()
                .zip(&mean)
                .zip(b)
                .map(|((x, mu), b)| (x - mu) * b)
                .sum();
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A transfer of `n` voxels of `bands²` coefficients from a seeded stream.
    fn random(n: usize, bands: usize, seed: u64) -> Transfer {
        let mut rng = Rng::new(seed, 1);
        Transfer {
            width: n,
            height: 1,
            shells: 1,
            bands,
            data: (0..n * bands * bands).map(|_| rng.unit() - 0.5).collect(),
        }
    }

    fn desc(clusters: usize, weights: usize) -> CpcaDesc {
        CpcaDesc {
            clusters,
            weights,
            iterations: 20,
            refine: 0,
            seed: 7,
        }
    }

    #[test]
    fn sloans_refinement_never_raises_the_error() {
        let t = random(400, 3, 10);
        let err = |refine| {
            let c = compress(
                &t,
                &CpcaDesc {
                    refine,
                    ..desc(6, 2)
                },
            )
            .unwrap();
            let r = c.reconstruct();
            r.data
                .iter()
                .zip(&t.data)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
        };
        let (plain, refined) = (err(0), err(5));
        assert!(refined <= plain * (1.0 + 1e-12), "{refined} after {plain}");
        assert!(
            refined < plain,
            "it moves some voxel on random data: {refined} {plain}"
        );
    }

    #[test]
    fn one_cluster_with_every_component_is_lossless() {
        let t = random(300, 3, 1);
        let c = compress(&t, &desc(1, 9)).unwrap();
        let worst = c.reconstruct().max_abs_diff(&t);
        assert!(worst < 1e-12, "{worst}");
    }

    #[test]
    fn the_light_is_the_reconstruction_dotted_with_the_environment() {
        let t = random(200, 3, 2);
        let c = compress(&t, &desc(4, 3)).unwrap();
        let e: Vec<f64> = (0..9).map(|i| 0.3 - 0.1 * i as f64).collect();
        let direct = c.reconstruct().light(&e);
        for (a, b) in c.light(&e).iter().zip(direct) {
            assert!((a - b).abs() < 1e-12, "{a} {b}");
        }
    }

    #[test]
    fn the_stored_values_and_projections_give_the_light() {
        let t = random(50, 3, 8);
        let c = compress(&t, &desc(3, 5)).unwrap();
        let e: Vec<f64> = (0..9).map(|i| 0.2 * i as f64 - 0.7).collect();
        let (stored, proj) = (c.stored(), c.table.projections(&e));
        for (v, want) in c.light(&e).iter().enumerate() {
            let s = &stored[v * 6..(v + 1) * 6];
            let p = &proj[s[0] as usize * 8..][..8];
            // The shaders' dot product: the id's slot counts 1.
            let got: f64 = (0..6)
                .map(|j| if j == 0 { 1.0 } else { s[j] } * p[j] as f64)
                .sum();
            assert!(
                (got - want).abs() < 1e-5 * want.abs().max(1.0),
                "{got} {want}"
            );
        }
    }

    #[test]
    fn the_white_furnace_holds_after_compression() {
        // An open voxel's transfer is √(4π) δ_i0; a constant environment L has e = L √(4π) δ_i0,
        // so every voxel's light is 4π L.
        let mut t = random(32, 3, 9);
        for v in t.data.chunks_exact_mut(9) {
            v.fill(0.0);
            v[0] = (4.0 * std::f64::consts::PI).sqrt();
        }
        let c = compress(&t, &desc(4, 3)).unwrap();
        let mut e = vec![0.0; 9];
        e[0] = 2.0 * (4.0 * std::f64::consts::PI).sqrt();
        for l in c.light(&e) {
            assert!((l - 8.0 * std::f64::consts::PI).abs() < 1e-12, "{l}");
        }
    }

    #[test]
    fn the_error_falls_as_the_weights_grow() {
        let t = random(400, 3, 3);
        let mut last = f64::INFINITY;
        for m in 0..=9 {
            let r = compress(&t, &desc(3, m)).unwrap().reconstruct();
            let err: f64 = r
                .data
                .iter()
                .zip(&t.data)
                .map(|(a, b)| (a - b).powi(2))
                .sum();
            assert!(err <= last + 1e-9, "M = {m}: {err} after {last}");
            last = err;
        }
        assert!(last < 1e-20, "M = K is exact per cluster: {last}");
    }

    #[test]
    fn the_same_seed_gives_the_same_bytes_on_one_and_two_threads() {
        let t = random(500, 4, 4);
        let run = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| compress(&t, &desc(6, 5)).unwrap())
        };
        assert_eq!(run(1), run(2));
    }

    #[test]
    fn degenerate_inputs_give_finite_exact_results() {
        // Fewer distinct vectors than clusters: every cluster is exact at its mean.
        let mut t = random(4, 2, 5);
        let copy = t.data.clone();
        t.data.extend_from_slice(&copy);
        t.width = 8;
        let c = compress(&t, &desc(16, 0)).unwrap();
        assert_eq!(c.reconstruct().max_abs_diff(&t), 0.0);
        // One voxel in a cluster of its own.
        let one = random(1, 2, 6);
        let c = compress(&one, &desc(1, 2)).unwrap();
        assert_eq!(c.reconstruct().max_abs_diff(&one), 0.0);
        // An all-empty volume.
        let empty = Transfer {
            data: vec![0.0; 64 * 9],
            ..random(64, 3, 7)
        };
        let c = compress(&empty, &desc(3, 2)).unwrap();
        assert!(c.table.data.iter().chain(&c.w).all(|v| v.is_finite()));
        assert_eq!(c.reconstruct().max_abs_diff(&empty), 0.0);
        // Refusals name the field.
        let err = compress(&one, &desc(1, 5)).unwrap_err().to_string();
        assert!(err.contains("bake.weights"), "{err}");
        let err = compress(&one, &desc(0, 1)).unwrap_err().to_string();
        assert!(err.contains("bake.clusters"), "{err}");
    }
}
