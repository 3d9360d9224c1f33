//! Seeded, reproducible random streams for the actuator models (no global RNG).
//!
//! The generator is xoshiro256++ (`rand_xoshiro`), seeded from a `u64` through SplitMix64
//! (`SeedableRng::seed_from_u64`): the same seed gives the same numbers on every run and
//! platform. Independent streams of one seed are made by jumping: stream `n` is the generator
//! seeded with `seed` and advanced by `n` jumps of `2^128` draws, so streams never overlap.
//!
//! Streams used by this module: 0 for the parameter spread
//! ([`MotorModel::spread_six`](super::MotorModel::spread_six)), `1 + i` for the angle sensor
//! noise of actuator `i` ([`ActuatorSet`](super::ActuatorSet)).

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// The random generator of the actuator models.
pub type ActuatorRng = Xoshiro256PlusPlus;

/// Stream `stream` of `seed`: `seed_from_u64(seed)` advanced by `stream` jumps of `2^128` draws.
pub fn stream_rng(seed: u64, stream: u64) -> ActuatorRng {
    let mut rng = ActuatorRng::seed_from_u64(seed);
    for _ in 0..stream {
        rng.jump();
    }
    rng
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let first: Vec<u64> = {
            let mut rng = stream_rng(5, 0);
            (0..4).map(|_| rng.next_u64()).collect()
        };
        let again: Vec<u64> = {
            let mut rng = stream_rng(5, 0);
            (0..4).map(|_| rng.next_u64()).collect()
        };
        assert_eq!(first, again);
        let mut other_stream = stream_rng(5, 1);
        let mut other_seed = stream_rng(6, 0);
        assert_ne!(first[0], other_stream.next_u64());
        assert_ne!(first[0], other_seed.next_u64());
    }
}
