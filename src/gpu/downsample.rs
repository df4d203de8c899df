//! Mip chains rebuilt by compute: levels `1 ..` of an image, each the area-weighted mean of
//! the level below (`shaders/downsample.comp`), level 1 from a level-0 source that may be the
//! image's own level 0 or another image of its size and format. A frame's mip rebuild runs
//! this rather than `vkCmdBlitImage`: on llvmpipe a blit chain of a 64² × 60-layer `RGBA16F`
//! array took 11 ms a frame, the compute pass a fraction of it (docs/filtering.md, "Cost").

use ash::vk;

use super::barrier::{self, Access};
use super::context::Context;
use super::memory::Image;
use super::pipeline::{ComputePipeline, ComputePipelineDesc};
use super::shaders;
use crate::error::{Error, Result};

/// The pass for one image: its pipeline, a set per level written and the storage views those
/// sets name. Made by [`Context::create_downsample`], destroyed by
/// [`Context::destroy_downsample`].
pub struct Downsample {
    pipeline: ComputePipeline,
    pool: vk::DescriptorPool,
    /// Set `k − 1` reads level `k − 1` (for `k = 1` the source) and writes level `k`.
    sets: Vec<vk::DescriptorSet>,
    views: Vec<vk::ImageView>,
    /// The image's level sizes and layers, for the dispatches.
    sizes: Vec<[u32; 2]>,
    layers: u32,
}

impl Context {
    /// The pass that rebuilds levels `1 ..` of `dst` from `src`'s level 0 (`src` may be
    /// `dst`). Both images are `RGBA16F` or `RG16F`, with `STORAGE` usage, of the same level-0
    /// size, layers and format. A one-level `dst` gives a pass that records nothing.
    pub fn create_downsample(&self, name: &str, src: &Image, dst: &Image) -> Result<Downsample> {
        let spirv = match dst.format {
            vk::Format::R16G16B16A16_SFLOAT => shaders::DOWNSAMPLE_RGBA16F,
            vk::Format::R16G16_SFLOAT => shaders::DOWNSAMPLE_RG16F,
            other => {
                return Err(Error::Argument {
                    field: "create_downsample: dst",
                    value: format!("{other:?}"),
                    allowed: "R16G16B16A16_SFLOAT or R16G16_SFLOAT".into(),
                })
            }
        };
        let same = src.format == dst.format
            && src.level_size(0) == dst.level_size(0)
            && src.layers == dst.layers;
        if !same {
            return Err(Error::Argument {
                field: "create_downsample: src",
                value: format!("{:?} {:?} × {}", src.format, src.level_size(0), src.layers),
                allowed: format!(
                    "dst's {:?} {:?} × {}",
                    dst.format,
                    dst.level_size(0),
                    dst.layers
                ),
            });
        }
        use vk::DescriptorType as T;
        let pipeline = self.create_compute_pipeline(&ComputePipelineDesc {
            name,
            spirv,
            bindings: &[T::STORAGE_IMAGE, T::STORAGE_IMAGE],
            push_constant_bytes: 0,
            specialization: &[],
        })?;
        let mut pass = Downsample {
            pipeline,
            pool: vk::DescriptorPool::null(),
            sets: vec![],
            views: vec![],
            sizes: (0..dst.levels).map(|l| dst.level_size(l)).collect(),
            layers: dst.layers,
        };
        match self.fill_downsample(&mut pass, name, src, dst) {
            Ok(()) => Ok(pass),
            Err(e) => {
                self.destroy_downsample(pass);
                Err(e)
            }
        }
    }

    /// The views, pool and sets of `pass` (each kept in `pass` as soon as it exists).
    fn fill_downsample(
        &self,
        pass: &mut Downsample,
        name: &str,
        src: &Image,
        dst: &Image,
    ) -> Result<()> {
        let n = dst.levels;
        if n == 1 {
            return Ok(());
        }
        pass.views.push(self.create_level_view(src, 0)?);
        for level in 1..n {
            pass.views.push(self.create_level_view(dst, level)?);
        }
        use vk::DescriptorType as T;
        pass.pool = self.create_descriptor_pool(name, n - 1, &[(T::STORAGE_IMAGE, 2 * (n - 1))])?;
        let layouts = vec![pass.pipeline.set_layout; (n - 1) as usize];
        pass.sets = self.allocate_descriptor_sets(pass.pool, &layouts)?;
        let info = |view| {
            [vk::DescriptorImageInfo::default()
                .image_view(view)
                .image_layout(vk::ImageLayout::GENERAL)]
        };
        let infos: Vec<_> = pass.views.iter().map(|&v| info(v)).collect();
        let writes: Vec<_> = pass
            .sets
            .iter()
            .enumerate()
            .flat_map(|(k, &set)| {
                [
                    super::descriptors::write(set, 0, T::STORAGE_IMAGE).image_info(&infos[k]),
                    super::descriptors::write(set, 1, T::STORAGE_IMAGE).image_info(&infos[k + 1]),
                ]
            })
            .collect();
        // SAFETY: the sets, views and layout belong to this device.
        unsafe { self.device.update_descriptor_sets(&writes, &[]) };
        Ok(())
    }

    /// Destroys a pass made by [`Context::create_downsample`] (once the GPU is done with it).
    pub fn destroy_downsample(&self, pass: Downsample) {
        self.destroy_descriptor_pool(pass.pool);
        for v in pass.views {
            self.destroy_view(v);
        }
        self.destroy_compute_pipeline(pass.pipeline);
    }
}

impl Downsample {
    /// Records the rebuild of levels `1 ..` of `dst` (the image the pass was made for): they
    /// go from `prev` (their last use; discarded) to `next`, level by level from the source's
    /// level 0.
    ///
    /// # Safety
    /// * `cmd` is a command buffer of `device` in the recording state, outside a render pass;
    ///   `dst` and the source are alive until it completes.
    /// * The source's level 0 is in `GENERAL` with its writes visible to compute storage
    ///   reads (`Access::ComputeRead`) when the pass runs.
    pub unsafe fn record(
        &self,
        device: &ash::Device,
        cmd: vk::CommandBuffer,
        dst: &Image,
        prev: Access,
        next: Access,
    ) {
        let n = self.sizes.len() as u32;
        if n == 1 {
            return;
        }
        // SAFETY: the caller's contract; each dispatch reads a level made readable and writes
        // one made writable by the barriers before it.
        unsafe {
            let to_write = barrier::image_levels(dst.raw, prev, Access::ComputeWrite, 1, n - 1);
            barrier::record(device, cmd, &[], &[to_write]);
            for (k, &set) in self.sets.iter().enumerate() {
                let [w, h] = self.sizes[k + 1];
                let groups = [w.div_ceil(8), h.div_ceil(8), self.layers];
                self.pipeline.record_dispatch(device, cmd, set, &[], groups);
                let level = k as u32 + 1;
                let done = barrier::image_levels(
                    dst.raw,
                    Access::ComputeWrite,
                    Access::ComputeRead,
                    level,
                    1,
                );
                barrier::record(device, cmd, &[], &[done]);
            }
            let last = barrier::image_levels(dst.raw, Access::ComputeRead, next, 1, n - 1);
            barrier::record(device, cmd, &[], &[last]);
        }
    }
}

/// Records `write`, a compute pass writing level 0 of `dst` and, where given, `source` (the
/// image `mips` builds `dst`'s chain from; without one the chain starts from `dst`'s own
/// level 0), then the rebuild of levels `1 ..` by `mips` (`None`: no rebuild, level 0 alone is
/// read), with the barriers around both.
///
/// On entry level 0 of `dst` was last read as `sampled` and `source` is in
/// `Access::ComputeRead`; on exit `dst` is readable as `sampled` (every level rebuilt) and
/// `source` is in `Access::ComputeRead` again, for the next frame's call.
///
/// # Safety
/// * `cmd` is a command buffer of `device` in the recording state, outside a render pass;
///   the images are alive until it completes; `mips` was made for `dst` from `source` (or
///   `dst`).
/// * `write` records into `cmd` only writes of level 0 of `dst` and of `source`.
pub unsafe fn record_level0_and_chain(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    (dst, source): (&Image, Option<&Image>),
    mips: Option<&Downsample>,
    sampled: Access,
    write: impl FnOnce(),
) {
    let level0 = |prev, next| barrier::image_levels(dst.raw, prev, next, 0, 1);
    let source_to = |prev, next| source.map(|s| barrier::image(s.raw, prev, next));
    // The chain reads level 0 itself where there is no source.
    let read_by_chain = source.is_none() && mips.is_some();
    let after = if read_by_chain {
        Access::ComputeRead
    } else {
        sampled
    };
    // SAFETY: the caller's contract; every write and read is ordered by the barrier before it.
    unsafe {
        let to_write: Vec<_> = std::iter::once(level0(sampled, Access::ComputeWrite))
            .chain(source_to(Access::ComputeRead, Access::ComputeWrite))
            .collect();
        barrier::record(device, cmd, &[], &to_write);
        write();
        let ready: Vec<_> = std::iter::once(level0(Access::ComputeWrite, after))
            .chain(source_to(Access::ComputeWrite, Access::ComputeRead))
            .collect();
        barrier::record(device, cmd, &[], &ready);
        if let Some(m) = mips {
            m.record(device, cmd, dst, sampled, sampled);
            if read_by_chain {
                barrier::record(device, cmd, &[], &[level0(after, sampled)]);
            }
        }
    }
}
