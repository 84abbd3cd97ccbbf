//! cargo-fuzz target: see `fuzz/common.rs` (`load_json`).
#![no_main]

#[path = "../common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| common::load_json(data));
