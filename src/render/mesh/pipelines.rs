//! The mesh renderer's graphics pipelines: the skin, and per built mode the shells and (with
//! fins) the fins. Shells and fins come in the same families of shaders (build.rs): the floor
//! (no rotated light), the lit atlas, and per-fragment reconstruction for the band count's
//! `ceil(K/4)` layers; only their vertex input and rasterization differ.

use ash::vk;

use super::desc::{MeshRendererDesc, MAX_MESH_BANDS};
use super::Mode;
use crate::error::{Error, Result};
use crate::gpu::graphics::GraphicsPipelineDesc;
use crate::gpu::{shaders, Context};

/// Which draws a family of shaders is for.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Family {
    /// Indexed draws of the host's vertex streams, back faces culled.
    Shells,
    /// Edge quads whose vertex shader pulls the host's streams, both faces.
    Fins,
}

/// A family's (vertex, fragment) pairs: the floor, the lit atlas, per-fragment light.
pub(super) struct Shaders {
    family: Family,
    /// The opaque skin's (the plain floor pair in every order).
    pub(super) skin: (&'static [u8], &'static [u8]),
    pub(super) floor: (&'static [u8], &'static [u8]),
    texture: (&'static [u8], &'static [u8]),
    fragment: (&'static [u8], &'static [u8]),
}

/// What every pipeline of a renderer shares.
pub(super) struct Pipelines<'a> {
    pub(super) ctx: &'a Context,
    pub(super) desc: &'a MeshRendererDesc<'a>,
    pub(super) layout: vk::PipelineLayout,
    /// `tint.glsl`'s TINT (specialization constant 1).
    pub(super) tint: bool,
    /// `strand.glsl`'s SPECULAR (specialization constant 2).
    pub(super) specular: bool,
    /// `mask.glsl`'s MASK (specialization constant 3).
    pub(super) masked: bool,
    /// `mesh_shade.glsl`'s ATLAS_APART (specialization constant 5).
    pub(super) atlas_apart: bool,
    /// `mesh_shade.glsl`'s PREFILTER and MIPS (constants 6 and 7).
    pub(super) prefilter: bool,
    pub(super) mips: bool,
    /// The exact order: the shells' and fins' fragments go to the per-pixel lists
    /// (`include/oit.glsl`); the skin stays the plain floor shader's.
    pub(super) exact: bool,
    /// The sorted order: the shells' and fins' vertex shaders clip each draw to its depth
    /// slab (SLICED); the skin stays the plain floor shader's.
    pub(super) sliced: bool,
}

impl Pipelines<'_> {
    /// `family`'s shaders for `layers` layers of rotated light (from `bands`, for the error).
    pub(super) fn family(&self, family: Family, layers: usize, bands: usize) -> Result<Shaders> {
        let (pick, texture): (fn(usize) -> _, _) = match family {
            Family::Shells => (shaders::mesh_shaders, shaders::MESH_TEXTURE),
            Family::Fins => (shaders::mesh_fin_shaders, shaders::MESH_FIN_TEXTURE),
        };
        let bad = || Error::Argument {
            field: "bake.bands",
            value: bands.to_string(),
            allowed: format!("1 ..= {MAX_MESH_BANDS}"),
        };
        let (Some(floor), Some(fragment)) = (pick(0), pick(layers)) else {
            return Err(bad());
        };
        if self.sliced {
            let vertex: fn(usize) -> Option<&'static [u8]> = match family {
                Family::Shells => shaders::mesh_sliced_vertex,
                Family::Fins => shaders::mesh_fin_sliced_vertex,
            };
            let (Some(v0), Some(v)) = (vertex(0), vertex(layers)) else {
                return Err(bad());
            };
            return Ok(Shaders {
                family,
                skin: floor,
                floor: (v0, floor.1),
                texture: (v0, texture),
                fragment: (v, fragment.1),
            });
        }
        if !self.exact {
            return Ok(Shaders {
                family,
                skin: floor,
                floor,
                texture: (floor.0, texture),
                fragment,
            });
        }
        let (exact, exact_texture): (fn(usize) -> _, _) = match family {
            Family::Shells => (shaders::mesh_exact_fragment, shaders::MESH_EXACT_TEXTURE),
            Family::Fins => (
                shaders::mesh_fin_exact_fragment,
                shaders::MESH_FIN_EXACT_TEXTURE,
            ),
        };
        let (Some(exact_floor), Some(exact_fragment)) = (exact(0), exact(layers)) else {
            return Err(bad());
        };
        Ok(Shaders {
            family,
            skin: floor,
            floor: (floor.0, exact_floor),
            texture: (floor.0, exact_texture),
            fragment: (fragment.0, exact_fragment),
        })
    }

    /// The opaque skin (the floor shaders' skin path), with depth writes.
    pub(super) fn skin(&self, floor: (&[u8], &[u8])) -> Result<vk::Pipeline> {
        self.create(Family::Shells, floor, false, "furprt mesh skin")
    }

    /// A blended pipeline of `s` for every mode marked in `built`, into `out` (by
    /// [`Mode::index`]; null where not built).
    pub(super) fn per_mode(
        &self,
        s: &Shaders,
        built: &[bool; 3],
        out: &mut [vk::Pipeline; 3],
    ) -> Result<()> {
        let what = match s.family {
            Family::Shells => "shells",
            Family::Fins => "fins",
        };
        for (mode, pair, how) in [
            (Mode::Fragment, s.fragment, "fragment mode"),
            (Mode::Texture, s.texture, "lit atlas"),
            (Mode::Floor, s.floor, "floor"),
        ] {
            if built[mode.index()] {
                let name = format!("furprt mesh {what} ({how})");
                out[mode.index()] = self.create(s.family, pair, true, &name)?;
            }
        }
        Ok(())
    }

    /// Texture mode's shells at a level of detail > 0 (`mesh_shade.glsl`'s LOD_ALPHA).
    pub(super) fn texture_lod(&self, s: &Shaders) -> Result<vk::Pipeline> {
        let name = "furprt mesh shells (lit atlas, at a level of detail)";
        self.create_with(s.family, s.texture, true, name, true)
    }

    fn create(
        &self,
        family: Family,
        shaders: (&[u8], &[u8]),
        blended: bool,
        name: &str,
    ) -> Result<vk::Pipeline> {
        self.create_with(family, shaders, blended, name, false)
    }

    fn create_with(
        &self,
        family: Family,
        (vert, frag): (&[u8], &[u8]),
        blended: bool,
        name: &str,
        lod_alpha: bool,
    ) -> Result<vk::Pipeline> {
        let l = self.desc.layout;
        let strides = [
            l.position_stride,
            l.normal_stride,
            l.uv_stride,
            l.atlas_uv_stride,
        ];
        let bindings: Vec<_> = strides
            .iter()
            .enumerate()
            .map(|(i, s)| {
                vk::VertexInputBindingDescription::default()
                    .binding(i as u32)
                    .stride(*s)
                    .input_rate(vk::VertexInputRate::VERTEX)
            })
            .collect();
        let f3 = vk::Format::R32G32B32_SFLOAT;
        let f2 = vk::Format::R32G32_SFLOAT;
        let attributes = [(0, f3), (1, f3), (2, f2), (3, f2)].map(|(i, f)| {
            vk::VertexInputAttributeDescription::default()
                .location(i)
                .binding(i)
                .format(f)
                .offset(0)
        });
        use vk::PrimitiveTopology as P;
        let (vertex_bindings, vertex_attributes, cull, topology) = match family {
            Family::Shells => (
                &bindings[..],
                &attributes[..],
                vk::CullModeFlags::BACK,
                P::TRIANGLE_LIST,
            ),
            // A fin is a 4-vertex strip (mesh_fin.vert).
            Family::Fins => (&[][..], &[][..], vk::CullModeFlags::NONE, P::TRIANGLE_STRIP),
        };
        self.ctx.create_graphics_pipeline(&GraphicsPipelineDesc {
            name,
            vert,
            frag,
            // `tint.glsl`'s TINT (constant 1), `strand.glsl`'s SPECULAR (2), `mask.glsl`'s
            // MASK (3), `mesh_shade.glsl`'s LOD_ALPHA (4), ATLAS_APART (5), PREFILTER (6) and
            // MIPS (7), `mesh_io.glsl`'s SLICED (8); constant 0 is unused by these shaders.
            specialization: &[
                0,
                self.tint as u32,
                self.specular as u32,
                self.masked as u32,
                lod_alpha as u32,
                self.atlas_apart as u32,
                self.prefilter as u32,
                self.mips as u32,
                self.sliced as u32,
            ],
            vertex_bindings,
            vertex_attributes,
            topology,
            cull,
            blended,
            target: self.desc.target,
            layout: self.layout,
        })
    }
}
