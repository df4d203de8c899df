//! Where a file's fur grows (docs/characters.md, "Where fur grows"): the primitives a scene
//! names (`[mesh] primitives`) and the red channel of `COLOR_0` (`[mesh] mask = "color_0"`),
//! made into [`crate::mesh::Mesh::fur_mask`], one factor per vertex. A primitive left out gets
//! 0 (drawn as bare skin); a kept one gets its `COLOR_0` red, or 1.

use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::Semantic;

use super::{check_accessor, read_all, Ctx};
use crate::error::Result;

/// What grows fur in a file ([`crate::mesh::Character::load_gltf_with`]); `Default`: every
/// primitive, with no mask, and the mesh has no `fur_mask`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct FurSelect {
    /// Primitives with fur, each named by its mesh (all its primitives), `MESH/INDEX` (one of
    /// them; `MESH` is the mesh's name or `#i` for the file's i-th mesh) or its material's
    /// name. Empty: all. A name that matches no primitive is refused.
    pub primitives: Vec<String>,
    /// Scale the fur by `COLOR_0`'s red channel (float, or normalised u8 / u16; RGB or RGBA),
    /// where a primitive has one.
    pub colour_mask: bool,
}

impl FurSelect {
    /// Whether the mesh needs a mask at all.
    pub(super) fn masks(&self) -> bool {
        self.colour_mask || !self.primitives.is_empty()
    }
}

/// The names a primitive answers to, in the order listed in errors.
fn names(mesh: &gltf::Mesh<'_>, prim: &gltf::Primitive<'_>) -> Vec<String> {
    let label = mesh
        .name()
        .map(str::to_string)
        .unwrap_or_else(|| format!("#{}", mesh.index()));
    let mut out = vec![format!("{label}/{}", prim.index()), label];
    if let Some(m) = prim.material().name() {
        out.push(m.to_string());
    }
    out
}

/// Tracks which of a [`FurSelect`]'s names matched, and every name seen, for the error.
pub(super) struct Matches<'a> {
    select: &'a FurSelect,
    hit: Vec<bool>,
    seen: Vec<String>,
}

impl<'a> Matches<'a> {
    pub(super) fn new(select: &'a FurSelect) -> Matches<'a> {
        Matches {
            select,
            hit: vec![false; select.primitives.len()],
            seen: vec![],
        }
    }

    /// The mask of a primitive's `n` vertices, or `None` when the mesh needs none.
    pub(super) fn primitive(
        &mut self,
        cx: &Ctx<'_>,
        mesh: &gltf::Mesh<'_>,
        prim: &gltf::Primitive<'_>,
        buffers: &[Vec<u8>],
        n: usize,
    ) -> Result<Option<Vec<f32>>> {
        if !self.select.masks() {
            return Ok(None);
        }
        let names = names(mesh, prim);
        let mut kept = self.select.primitives.is_empty();
        for (i, want) in self.select.primitives.iter().enumerate() {
            if names.contains(want) {
                self.hit[i] = true;
                kept = true;
            }
        }
        for name in names {
            if !self.seen.contains(&name) {
                self.seen.push(name);
            }
        }
        if !kept {
            return Ok(Some(vec![0.0; n]));
        }
        let (Some(a), true) = (prim.get(&Semantic::Colors(0)), self.select.colour_mask) else {
            return Ok(Some(vec![1.0; n]));
        };
        let label = mesh.name().unwrap_or("-");
        let field = format!("primitives[{}].COLOR_0", prim.index());
        let types = [DataType::F32, DataType::U8, DataType::U16];
        // One of two shapes: check against the one it claims, so the error names the other.
        let dims = if a.dimensions() == Dimensions::Vec3 {
            Dimensions::Vec3
        } else {
            Dimensions::Vec4
        };
        check_accessor(cx, label, &field, &a, dims, &types, n as u64)?;
        let reader = prim.reader(|b| buffers.get(b.index()).map(|v| &v[..]));
        let rgba = read_all(
            cx,
            label,
            &field,
            n,
            reader.read_colors(0).map(|c| c.into_rgba_f32()),
        )?;
        if let Some(i) = rgba.iter().position(|c| !(0.0..=1.0).contains(&c[0])) {
            return Err(cx.err(
                label,
                &format!("{field}[{i}]"),
                format!("red {}; allowed 0 ..= 1", rgba[i][0]),
            ));
        }
        Ok(Some(rgba.iter().map(|c| c[0]).collect()))
    }

    /// Refuses a name that matched no primitive, listing the names there are.
    pub(super) fn finish(self, cx: &Ctx<'_>) -> Result<()> {
        if let Some(i) = self.hit.iter().position(|h| !h) {
            let mut list = self.seen.clone();
            list.truncate(24);
            return Err(cx.err(
                "-",
                "primitives",
                format!(
                    "\"{}\" names no primitive; the file's are {}{}",
                    self.select.primitives[i],
                    list.join(", "),
                    if self.seen.len() > 24 { ", …" } else { "" }
                ),
            ));
        }
        Ok(())
    }
}
