//! The GPU skinning pass (`shaders/mesh_skin.comp`) on the machine's Vulkan device (lavapipe
//! in CI), validation on, against the CPU's f64 linear blend skinning (`Rig::skin`): every
//! vertex with one, two or four influences, weights that do not sum to 1, under turned,
//! moved and unevenly scaled joints.

mod common;

use common::{with_gpu, Xs};
use furprt::gpu::barrier::{self, Access};
use furprt::mesh::skin::{Joint, Rig, Skeleton};
use furprt::mesh::{anim::Trs, Mesh};
use furprt::render::mesh::{GpuSkin, SkinDesc};
use furprt::render::MeshUpload;
use glam::{DMat4, DQuat, DVec3, Mat4};

const JOINTS: usize = 5;

/// Joint matrices `T · R · S`: moved up to 1, turned up to 90° about a random axis, scaled
/// 0.6–1.5 unevenly.
fn joint_matrices(rng: &mut Xs) -> Vec<DMat4> {
    (0..JOINTS)
        .map(|_| {
            let axis = DVec3::new(
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            )
            .normalize();
            let r = DQuat::from_axis_angle(axis, rng.range(0.0, 1.6));
            let s = DVec3::new(
                rng.range(0.6, 1.5),
                rng.range(0.6, 1.5),
                rng.range(0.6, 1.5),
            );
            let t = DVec3::new(
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            );
            DMat4::from_scale_rotation_translation(s, r, t)
        })
        .collect()
}

/// Influences by vertex: one (weight 2.5), two (0.3, 1.1) or four (random), in turn; no sum is 1.
fn influences(n: usize, rng: &mut Xs) -> (Vec<[u16; 4]>, Vec<[f32; 4]>) {
    let mut j = vec![];
    let mut w = vec![];
    for v in 0..n {
        let pick = |rng: &mut Xs| (rng.next() * JOINTS as f64) as u16 % JOINTS as u16;
        match v % 3 {
            0 => {
                j.push([pick(rng), 0, 0, 0]);
                w.push([2.5, 0.0, 0.0, 0.0]);
            }
            1 => {
                j.push([pick(rng), pick(rng), 0, 0]);
                w.push([0.3, 1.1, 0.0, 0.0]);
            }
            _ => {
                j.push([0, 1, 2, 3].map(|k| ((k as usize + v) % JOINTS) as u16));
                w.push([0; 4].map(|_| rng.range(0.1, 1.0) as f32));
            }
        }
    }
    (j, w)
}

/// The GPU pass writes what `Rig::skin` computes in f64: positions within 1e-5 of the posed
/// mesh's extent, normals and tangents within 1e-5, handedness equal, for each influence count.
#[test]
fn gpu_skinning_matches_the_cpu_reference() {
    let bind = Mesh::torus(1.0, 0.4, 32, 16).unwrap();
    let n = bind.vertex_count();
    let mut rng = Xs(0x005e_ed0f_5c1e);
    let (joints, weights) = influences(n, &mut rng);
    let skeleton = Skeleton::new(vec![None; JOINTS], vec![Trs::IDENTITY; JOINTS]).unwrap();
    let palette = (0..JOINTS)
        .map(|node| Joint {
            node,
            inverse_bind: Mat4::IDENTITY,
        })
        .collect();
    // The reference normalises its copy of the weights; the GPU gets them as they are.
    let rig = Rig::new(
        "test",
        skeleton,
        palette,
        joints.clone(),
        weights.clone(),
        vec![],
        n,
    )
    .unwrap();
    for round in 0..3 {
        let m = joint_matrices(&mut rng);
        let want = rig.skin(&bind, &m);
        let m32: Vec<Mat4> = m.iter().map(|j| j.as_mat4()).collect();
        let (p, nrm, tan) = with_gpu(|ctx| {
            let upload = MeshUpload::new(ctx, &bind).unwrap();
            let mut skin = GpuSkin::new(
                ctx,
                &SkinDesc {
                    bind: &bind,
                    joints: &joints,
                    weights: &weights,
                    joint_count: JOINTS,
                },
            )
            .unwrap();
            let targets = upload.skin_targets().unwrap();
            let vertices = upload.buffers().unwrap().position.buffer;
            ctx.submit_and_wait("skin test", |cmd| {
                unsafe {
                    skin.record(ctx, cmd, &m32, &targets, round % 2)?;
                    let b = barrier::buffer(vertices, Access::ComputeWrite, Access::HostRead);
                    barrier::record(&ctx.device, cmd, &[b], &[]);
                }
                Ok(())
            })
            .unwrap();
            let out = upload.read_frames().unwrap();
            skin.destroy(ctx).unwrap();
            let mut upload = upload;
            upload.destroy(ctx).unwrap();
            out
        });
        let extent = want.bounding_diagonal() as f32;
        let mut worst = [0.0f32; 3];
        for v in 0..n {
            let e = [
                (p[v] - want.positions[v]).length() / extent,
                (nrm[v] - want.normals[v]).length(),
                (tan[v].truncate() - want.tangents[v].truncate()).length(),
            ];
            for k in 0..3 {
                worst[k] = worst[k].max(e[k]);
            }
            assert_eq!(tan[v].w, want.tangents[v].w, "vertex {v}: handedness");
        }
        eprintln!(
            "round {round}: worst position error {:.1e} of the extent, normal {:.1e}, tangent {:.1e}",
            worst[0], worst[1], worst[2]
        );
        assert!(worst.iter().all(|e| *e < 1e-5), "{worst:?}");
    }
}

/// Bad influences and matrices are one line each, never a panic.
#[test]
fn bad_skins_are_refused_in_one_line() {
    let bind = Mesh::torus(1.0, 0.4, 8, 4).unwrap();
    let n = bind.vertex_count();
    with_gpu(|ctx| {
        let ok_j = vec![[0u16; 4]; n];
        let ok_w = vec![[1.0f32, 0.0, 0.0, 0.0]; n];
        let mut bad_j = ok_j.clone();
        bad_j[3] = [0, 7, 0, 0];
        let mut bad_w = ok_w.clone();
        bad_w[2] = [0.0, 0.0, 0.0, 0.0];
        let mut nan_w = ok_w.clone();
        nan_w[1][0] = f32::NAN;
        for (j, w, count, field) in [
            (
                &bad_j,
                &vec![[0.5f32, 0.5, 0.0, 0.0]; n],
                2,
                "SkinDesc::joints",
            ),
            (&ok_j, &bad_w, 1, "SkinDesc::weights"),
            (&ok_j, &nan_w, 1, "SkinDesc::weights"),
            (&ok_j, &ok_w, 0, "SkinDesc::joint_count"),
            (&ok_j[..n - 1].to_vec(), &ok_w, 1, "SkinDesc::joints"),
        ] {
            let e = GpuSkin::new(
                ctx,
                &SkinDesc {
                    bind: &bind,
                    joints: j,
                    weights: w,
                    joint_count: count,
                },
            )
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
            assert!(e.contains(field) && !e.contains('\n'), "{field}: {e}");
        }
        let mut skin = GpuSkin::new(
            ctx,
            &SkinDesc {
                bind: &bind,
                joints: &ok_j,
                weights: &ok_w,
                joint_count: 1,
            },
        )
        .unwrap();
        let upload = MeshUpload::new(ctx, &bind).unwrap();
        let t = upload.skin_targets().unwrap();
        let r = ctx.submit_and_wait("bad joints", |cmd| unsafe {
            skin.record(ctx, cmd, &[Mat4::IDENTITY, Mat4::IDENTITY], &t, 0)
        });
        let e = r.err().map(|e| e.to_string()).unwrap_or_default();
        assert!(e.contains("GpuSkin::record joints"), "{e}");
        skin.destroy(ctx).unwrap();
        let mut upload = upload;
        upload.destroy(ctx).unwrap();
    });
}
