//! Deferred destruction for embedding: furprt objects a host retires while the GPU may still
//! use them are destroyed once the host says the GPU has passed a point.
//!
//! # Design
//! The host names the point with a `u64` it controls: a frame number, or the value of a
//! timeline semaphore it signals after the last submission that used the object. furprt never
//! waits: [`Deferred::collect`] destroys exactly the objects retired with a value `≤` the one
//! the host reports complete, in the order they were retired.

use super::Context;
use crate::error::Result;

/// Anything furprt created that owns Vulkan objects and can destroy them.
pub trait Destroy {
    /// Destroys every object this value created (the GPU must be done with them).
    fn destroy(&mut self, ctx: &Context) -> Result<()>;
}

/// Objects waiting for the GPU to pass a host-chosen value.
#[derive(Default)]
pub struct Deferred {
    queue: Vec<(u64, Box<dyn Destroy + Send>)>,
}

impl Deferred {
    pub fn new() -> Deferred {
        Deferred::default()
    }

    /// Queues `object` for destruction once the host reports `after` complete.
    pub fn retire(&mut self, after: u64, object: impl Destroy + Send + 'static) {
        self.queue.push((after, Box::new(object)));
    }

    /// Destroys every object retired with a value `≤ completed` (the host has seen the GPU
    /// pass it: a waited fence, a frame index, or `vkGetSemaphoreCounterValue`). Returns the
    /// first error, after trying all of them.
    pub fn collect(&mut self, ctx: &Context, completed: u64) -> Result<()> {
        let mut result = Ok(());
        let mut keep = vec![];
        for (after, mut object) in self.queue.drain(..) {
            if after <= completed {
                let r = object.destroy(ctx);
                if result.is_ok() {
                    result = r;
                }
            } else {
                keep.push((after, object));
            }
        }
        self.queue = keep;
        result
    }

    /// Objects still waiting.
    pub fn pending(&self) -> usize {
        self.queue.len()
    }
}
