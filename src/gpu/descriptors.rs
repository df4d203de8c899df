//! Descriptor pools sized from the sets they will hold, and set allocation.

use ash::vk;

use super::Context;
use crate::error::{Error, Result};

impl Context {
    /// A descriptor pool for `max_sets` sets holding, in all, `counts[i].1` descriptors of type
    /// `counts[i].0` (types with a count of 0 are left out). Named `name`; the caller destroys
    /// it with [`Context::destroy_descriptor_pool`], which frees its sets.
    pub fn create_descriptor_pool(
        &self,
        name: &str,
        max_sets: u32,
        counts: &[(vk::DescriptorType, u32)],
    ) -> Result<vk::DescriptorPool> {
        let sizes: Vec<vk::DescriptorPoolSize> = counts
            .iter()
            .filter(|(_, n)| *n > 0)
            .map(|(ty, n)| {
                vk::DescriptorPoolSize::default()
                    .ty(*ty)
                    .descriptor_count(*n)
            })
            .collect();
        // SAFETY: a valid create info for this device.
        let pool = unsafe {
            self.device.create_descriptor_pool(
                &vk::DescriptorPoolCreateInfo::default()
                    .max_sets(max_sets)
                    .pool_sizes(&sizes),
                None,
            )
        }
        .map_err(Error::vk("vkCreateDescriptorPool"))?;
        self.name(pool, name);
        Ok(pool)
    }

    /// One set from `pool` per layout in `layouts`, in order.
    pub fn allocate_descriptor_sets(
        &self,
        pool: vk::DescriptorPool,
        layouts: &[vk::DescriptorSetLayout],
    ) -> Result<Vec<vk::DescriptorSet>> {
        // SAFETY: the pool and the layouts belong to this device; the pool was sized for them.
        unsafe {
            self.device.allocate_descriptor_sets(
                &vk::DescriptorSetAllocateInfo::default()
                    .descriptor_pool(pool)
                    .set_layouts(layouts),
            )
        }
        .map_err(Error::vk("vkAllocateDescriptorSets"))
    }

    /// Destroys a pool made by [`Context::create_descriptor_pool`] and with it its sets (a
    /// null handle is ignored). The GPU must be done with the sets.
    pub fn destroy_descriptor_pool(&self, pool: vk::DescriptorPool) {
        if pool != vk::DescriptorPool::null() {
            // SAFETY: created by this context; its sets are no longer in use.
            unsafe { self.device.destroy_descriptor_pool(pool, None) };
        }
    }
}

/// The info of a whole buffer, for a storage or uniform buffer write.
pub fn whole_buffer(buffer: vk::Buffer) -> [vk::DescriptorBufferInfo; 1] {
    [vk::DescriptorBufferInfo::default()
        .buffer(buffer)
        .range(vk::WHOLE_SIZE)]
}

/// A descriptor write of `ty` at `binding` of `set` (the caller adds the buffer, image or
/// texel-view info).
pub fn write(
    set: vk::DescriptorSet,
    binding: u32,
    ty: vk::DescriptorType,
) -> vk::WriteDescriptorSet<'static> {
    vk::WriteDescriptorSet::default()
        .dst_set(set)
        .dst_binding(binding)
        .descriptor_type(ty)
}
