//! `sh_table.comp` run alone, so the tests can hold the GLSL SH basis against the Rust one.

use ash::vk;
use gpu_allocator::MemoryLocation;

use super::abi::{pack_directions, ShPush, WORKGROUP};
use crate::error::{Error, Result};
use crate::gpu::barrier::{self, Access};
use crate::gpu::descriptors::write;
use crate::gpu::memory::{Buffer, BufferDesc};
use crate::gpu::pipeline::{ComputePipeline, ComputePipelineDesc};
use crate::gpu::{shaders, Context};
use crate::sh;

/// `sh_table.comp`'s pipeline: the directions in, the weighted SH table out (two storage
/// buffers), [`ShPush`] as push constants.
pub(super) fn pipeline(ctx: &Context, name: &str) -> Result<ComputePipeline> {
    use vk::DescriptorType as T;
    ctx.create_compute_pipeline(&ComputePipelineDesc {
        name,
        spirv: shaders::SH_TABLE,
        bindings: &[T::STORAGE_BUFFER, T::STORAGE_BUFFER],
        push_constant_bytes: std::mem::size_of::<ShPush>() as u32,
        specialization: &[],
    })
}

/// Runs `sh_table.comp` alone: `w·Y_i(d)` for each `(d, w)`, as the GPU computes it (row `j`
/// holds direction `j`'s `bands²` values). This is how the tests hold the GLSL basis against
/// the Rust one.
pub fn eval_sh_table(ctx: &Context, dirs: &[(glam::DVec3, f64)], bands: usize) -> Result<Vec<f32>> {
    if bands == 0 || bands > shaders::MAX_BANDS || dirs.is_empty() {
        return Err(Error::Argument {
            field: "bands / directions",
            value: format!("{bands} bands, {} directions", dirs.len()),
            allowed: format!(
                "1 ..= {} bands and at least one direction",
                shaders::MAX_BANDS
            ),
        });
    }
    let k = sh::num_coeffs(bands);
    let input = ctx.create_upload(
        "furprt sh test directions",
        vk::BufferUsageFlags::STORAGE_BUFFER,
        &pack_directions(dirs.iter().copied()),
    )?;
    let mut created: Vec<Buffer> = vec![];
    let result = (|| {
        let output = ctx.create_buffer(&BufferDesc {
            name: "furprt sh test table",
            size: (dirs.len() * k * 4) as u64,
            usage: vk::BufferUsageFlags::STORAGE_BUFFER,
            location: MemoryLocation::GpuToCpu,
        })?;
        created.push(output);
        let output = &created[0];
        use vk::DescriptorType as T;
        let p = pipeline(ctx, "furprt sh_table (test)")?;
        let d = &ctx.device;
        let pool = match ctx.create_descriptor_pool(
            "furprt sh test descriptors",
            1,
            &[(T::STORAGE_BUFFER, 2)],
        ) {
            Ok(pool) => pool,
            Err(e) => {
                ctx.destroy_compute_pipeline(p);
                return Err(e);
            }
        };
        let run = (|| {
            let layouts = [p.set_layout];
            let set = ctx.allocate_descriptor_sets(pool, &layouts)?[0];
            ctx.name(set, "furprt sh test set");
            let bi = |b: &Buffer| {
                [vk::DescriptorBufferInfo::default()
                    .buffer(b.raw)
                    .range(vk::WHOLE_SIZE)]
            };
            let (i0, i1) = (bi(&input), bi(output));
            let writes = [
                write(set, 0, T::STORAGE_BUFFER).buffer_info(&i0),
                write(set, 1, T::STORAGE_BUFFER).buffer_info(&i1),
            ];
            unsafe { d.update_descriptor_sets(&writes, &[]) };
            ctx.submit_and_wait("furprt sh test", |cmd| {
                let push = ShPush {
                    num_dirs: dirs.len() as u32,
                    bands: bands as i32,
                };
                // SAFETY: fresh command buffer; all bound objects are alive until the wait ends.
                unsafe {
                    p.record_dispatch(
                        d,
                        cmd,
                        set,
                        bytemuck::bytes_of(&push),
                        [(dirs.len() as u32).div_ceil(WORKGROUP), 1, 1],
                    );
                    barrier::record(
                        d,
                        cmd,
                        &[barrier::buffer(
                            output.raw,
                            Access::ComputeWrite,
                            Access::HostRead,
                        )],
                        &[],
                    );
                }
                Ok(())
            })?;
            let raw = output.read()?;
            Ok(raw
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect())
        })();
        ctx.destroy_descriptor_pool(pool);
        ctx.destroy_compute_pipeline(p);
        run
    })();
    let mut freed = ctx.destroy_buffer(input);
    for b in created {
        freed = freed.and(ctx.destroy_buffer(b));
    }
    let v = result?;
    freed?;
    Ok(v)
}
