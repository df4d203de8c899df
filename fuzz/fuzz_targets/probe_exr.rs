//! The probe decoder on arbitrary .exr bytes: a probe (finite, non-negative luminance) or an
//! error, never a panic or an unbounded allocation.
#![no_main]
use furprt::light::probe::{Probe, ProbeFormat};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(p) = Probe::decode(data, ProbeFormat::Exr, "fuzz.exr") {
        assert!(p.data.iter().all(|v| v.is_finite() && *v >= 0.0));
        assert_eq!(p.data.len(), p.width * p.height);
    }
});
