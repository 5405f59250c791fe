//! Fuzz target: meshmatch-io's ansys parser must never panic.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    meshmatch_io::fuzz::ansys(data);
});
