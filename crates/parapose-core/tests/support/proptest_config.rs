//! The proptest configuration of the property tests: a fixed seed, an explicit number of cases
//! and no failure-persistence files (a failure found becomes an explicit regression test).
//! Include it with `#[path = "support/proptest_config.rs"] mod proptest_config;`.

use proptest::test_runner::{Config, RngAlgorithm, RngSeed};

/// `cases` cases drawn by ChaCha from `seed`.
pub fn config(cases: u32, seed: u64) -> Config {
    Config {
        cases,
        rng_algorithm: RngAlgorithm::ChaCha,
        rng_seed: RngSeed::Fixed(seed),
        failure_persistence: None,
        ..Config::default()
    }
}
