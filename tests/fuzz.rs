//! The fuzz targets of `fuzz/` on the stable toolchain: every corpus file, then bounded random
//! inputs (proptest, fixed seeds, a few seconds in all). With nightly and cargo-fuzz the same
//! targets run under libFuzzer: `cd fuzz && cargo +nightly fuzz run plan_small`. A crash found
//! either way becomes a file in `fuzz/corpus/<target>/` (kept in the repository, so it is
//! replayed here on every run) and a named test below.

#[path = "../fuzz/common.rs"]
mod common;

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use std::path::PathBuf;

fn corpus(target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus").join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    assert!(!files.is_empty(), "{} holds the corpus", dir.display());
    files.into_iter().map(|p| (p.clone(), std::fs::read(&p).unwrap())).collect()
}

fn config(seed: u64, cases: u32) -> Config {
    Config { cases, rng_seed: RngSeed::Fixed(seed), failure_persistence: None, ..Config::default() }
}

/// One byte edit: overwrite, insert or delete at a position (taken modulo the length).
fn mutate(mut b: Vec<u8>, edits: &[(u8, usize, u8)]) -> Vec<u8> {
    for &(op, at, byte) in edits {
        let n = b.len();
        match op % 3 {
            0 if n > 0 => b[at % n] = byte,
            1 => b.insert(at % (n + 1), byte),
            _ if n > 0 => {
                b.remove(at % n);
            }
            _ => {}
        }
    }
    b
}

#[test]
fn corpus_load_toml() {
    for (p, data) in corpus("load_toml") {
        eprintln!("{}", p.display());
        common::load_toml(&data);
    }
}

#[test]
fn corpus_load_json() {
    for (p, data) in corpus("load_json") {
        eprintln!("{}", p.display());
        common::load_json(&data);
    }
}

#[test]
fn corpus_plan_small() {
    let mut routes = 0;
    for (p, data) in corpus("plan_small") {
        eprintln!("{}", p.display());
        routes += common::plan_small(&data);
    }
    assert!(routes >= 5, "the corpus reaches the trajectory checks ({routes} routes)");
}

fn edits() -> impl Strategy<Value = Vec<(u8, usize, u8)>> {
    prop::collection::vec((any::<u8>(), any::<usize>(), any::<u8>()), 1..8)
}

proptest! {
    #![proptest_config(config(14, 400))]

    #[test]
    fn random_load_toml(pick in any::<prop::sample::Index>(), e in edits()) {
        let c = corpus("load_toml");
        common::load_toml(&mutate(c[pick.index(c.len())].1.clone(), &e));
    }

    #[test]
    fn random_load_json(pick in any::<prop::sample::Index>(), e in edits()) {
        let c = corpus("load_json");
        common::load_json(&mutate(c[pick.index(c.len())].1.clone(), &e));
    }
}

proptest! {
    #![proptest_config(config(15, 48))]

    #[test]
    fn random_plan_small(data in prop::collection::vec(any::<u8>(), 0..96)) {
        let _routes = common::plan_small(&data);
    }
}
