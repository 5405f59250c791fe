//! Fuzz target: meshmatch-io's vtu parser must never panic.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    meshmatch_io::fuzz::vtu(data);
});
