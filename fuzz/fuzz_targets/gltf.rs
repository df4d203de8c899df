//! The glTF loader on arbitrary bytes: a mesh that validates, or a one-line error, never a
//! panic (the loader also turns a panic inside the `gltf` crate into an error; the fuzzer
//! counts that as a finding). A file with a rig (skins, animations) is also posed by each of
//! its animations at its start, middle, end and past it: skinning and sampling never panic.
#![no_main]
use furprt::mesh::{Character, Mesh};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    match Mesh::decode_gltf(data, "fuzz.glb") {
        Ok(m) => m.validate("fuzz").unwrap(),
        Err(e) => {
            let e = e.to_string();
            assert!(!e.contains('\n') && !e.contains("panicked"), "{e}");
        }
    }
    if let Ok(Character { bind, rig: Some(rig) }) = Character::decode_gltf(data, "fuzz.glb") {
        for (i, a) in rig.animations.iter().enumerate() {
            let d = a.duration();
            for t in [0.0, 0.5 * d, d, d + 1.0] {
                let m = rig.skin(&bind, &rig.joint_matrices(&rig.pose(Some(i), t)));
                assert_eq!(m.vertex_count(), bind.vertex_count());
            }
        }
    }
});
