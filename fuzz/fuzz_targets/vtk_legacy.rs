//! Fuzz target: meshmatch-io's vtk_legacy parser must never panic.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    meshmatch_io::fuzz::vtk_legacy(data);
});
