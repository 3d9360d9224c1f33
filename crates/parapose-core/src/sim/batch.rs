//! Many runs of one simulation with different parameters, in parallel (for the optimisers).

use rayon::prelude::*;

use super::simulator::Simulation;
use super::summary::RunSummary;
use super::variant::Variant;
use crate::sim_error::SimError;

/// Run every variant of `simulation` (no signals recorded, so lags are NaN) on rayon's global
/// pool (all cores), in any order; result `i` is variant `i`'s. Each run is independent and
/// deterministic, so the results are bit-for-bit those of
/// [`Simulation::run_variant`] one at a time. A variant whose configuration is refused gives its
/// [`SimError`] and the others run.
pub fn simulate_batch(simulation: &Simulation, variants: &[Variant]) -> Vec<Result<RunSummary, SimError>> {
    variants.par_iter().with_max_len(1).map(|variant| simulation.run_variant(variant, None)).collect()
}
