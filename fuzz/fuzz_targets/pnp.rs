#![no_main]
//! Fuzz target: see ../bodies.rs.

#[path = "../bodies.rs"]
#[allow(dead_code)]
mod bodies;

libfuzzer_sys::fuzz_target!(|data: &[u8]| bodies::pnp(data));
