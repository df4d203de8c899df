//! The glTF loader on arbitrary bytes: a mesh that validates, or a one-line error, never a
//! panic (the loader also turns a panic inside the `gltf` crate into an error; the fuzzer
//! counts that as a finding).
#![no_main]
use furprt::mesh::Mesh;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    match Mesh::decode_gltf(data, "fuzz.glb") {
        Ok(m) => m.validate("fuzz").unwrap(),
        Err(e) => {
            let e = e.to_string();
            assert!(!e.contains('\n') && !e.contains("panicked"), "{e}");
        }
    }
});
