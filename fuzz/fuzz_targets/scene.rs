//! The scene loader on arbitrary text: it must return a scene or an error, never panic, and a
//! scene it accepts must validate and round-trip through its own TOML.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(scene) = furprt::Scene::from_toml(text, "fuzz") {
        assert!(scene.validate("fuzz").is_ok());
        let again = furprt::Scene::from_toml(&scene.to_toml(), "fuzz round trip");
        assert!(again.is_ok(), "accepted scene does not round-trip");
    }
});
