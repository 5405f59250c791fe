//! Fuzz target: meshmatch-io's surfaces parser must never panic.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    meshmatch_io::fuzz::surfaces(data);
});
