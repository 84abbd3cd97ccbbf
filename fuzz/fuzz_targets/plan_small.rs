//! cargo-fuzz target: see `fuzz/common.rs` (`plan_small`).
#![no_main]

#[path = "../common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    common::plan_small(data);
});
