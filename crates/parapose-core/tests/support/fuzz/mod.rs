//! The fuzz harness of the wire-format decoders (`docs/wire-formats.md`, "Fuzzing"): one
//! [`FuzzTarget`] per decoder, driven by [`run`] with seeded random bytes (the `cargo test`
//! bound in `tests/protocol_fuzz.rs`, the 10⁶-input run of `make fuzz`).
//!
//! A target reads its input from an [`arbitrary::Unstructured`]: the bytes choose a structure-
//! aware input (a valid encoding, then mutations of it), so the same target would take a
//! coverage-guided fuzzer's bytes unchanged. It decodes the input, checks the decoder against
//! an oracle written from the format's rules and checks the properties of what came out; a
//! failed check is a [`Violation`]. Every decoder call runs under the counting allocator.
//!
//! A new tracker protocol (NatNet, VRPN, QTM RT) adds one type implementing [`FuzzTarget`] and
//! one entry in [`targets`].
//!
//! Include it with `#[path = ".../support/fuzz/mod.rs"] mod fuzz;`: it installs the counting
//! allocator as the binary's global allocator.

#[path = "../counting_allocator.rs"]
pub mod counting_allocator;
#[path = "../ctrack_oracle.rs"]
pub mod ctrack_oracle;

pub mod ctrack;
pub mod datagram;
pub mod dynamixel;
pub mod mutate;
pub mod natnet;
pub mod qtm;
pub mod vrpn;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::{Duration, Instant};

use arbitrary::Unstructured;

use parapose_core::protocol::{
    ActuatorCommand, ActuatorState, PoseDatagram, ProtocolError, SetpointDatagram, PROTOCOL_ERROR_CODES,
};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// What one input broke: the check and what was seen.
pub type Violation = String;

/// What the inputs of one target did, counted by the target.
#[derive(Clone, Debug, Default)]
pub struct Tally {
    /// Inputs run.
    pub inputs: u64,
    /// Bytes given to the decoder.
    pub bytes: u64,
    /// Frames or datagrams accepted.
    pub accepted: u64,
    /// Frames or datagrams refused, by reason, indexed as [`PROTOCOL_ERROR_CODES`].
    pub refused: [u64; PROTOCOL_ERROR_CODES.len()],
    /// Heap allocations made inside the decoders.
    pub allocations: u64,
    /// Refusals of the decoders with their own error enum (VRPN's), by code.
    pub refused_codes: std::collections::BTreeMap<&'static str, u64>,
}

impl Tally {
    /// Counts one refusal under its code.
    pub fn refuse(&mut self, error: &ProtocolError) {
        let code = error.code();
        let index = PROTOCOL_ERROR_CODES.iter().position(|known| *known == code);
        // Every code is in the table (a unit test of the crate checks it): an unknown one is a
        // harness bug, which the count of the last slot would hide, so it panics.
        self.refused[index.expect("every ProtocolError code is in PROTOCOL_ERROR_CODES")] += 1;
    }

    /// Counts one refusal of a decoder with its own error enum, under its code.
    pub fn refuse_code(&mut self, code: &'static str) {
        *self.refused_codes.entry(code).or_default() += 1;
    }

    /// `(code, count)` of every reason seen, in the table's order (then the other codes').
    pub fn reasons(&self) -> impl Iterator<Item = (&'static str, u64)> + '_ {
        let table = PROTOCOL_ERROR_CODES.iter().zip(self.refused).filter(|(_, count)| *count > 0);
        table.map(|(c, n)| (*c, n)).chain(self.refused_codes.iter().map(|(c, n)| (*c, *n)))
    }
}

/// One decoder under fuzzing.
pub trait FuzzTarget {
    /// Name in reports (`"ctrack_stream"`).
    fn name(&self) -> &'static str;
    /// Random bytes an input draws on (the structure generated from them is bounded by it).
    fn input_bytes(&self) -> usize;
    /// Builds one input from `input`, decodes it and checks it, counting into `tally`.
    fn run_one(&mut self, input: &mut Unstructured<'_>, tally: &mut Tally) -> Result<(), Violation>;
}

/// Every decoder target, in report order.
pub fn targets() -> Vec<Box<dyn FuzzTarget>> {
    vec![
        Box::new(ctrack::CtrackStreamTarget::default()),
        Box::new(datagram::DatagramTarget::<PoseDatagram>::default()),
        Box::new(datagram::DatagramTarget::<ActuatorCommand>::default()),
        Box::new(datagram::DatagramTarget::<ActuatorState>::default()),
        Box::new(datagram::DatagramTarget::<SetpointDatagram>::default()),
        Box::new(datagram::EnvelopeTarget::default()),
        Box::new(natnet::NatNetTarget::default()),
        Box::new(vrpn::VrpnTarget::default()),
        Box::new(dynamixel::DynamixelStreamTarget::default()),
        Box::new(qtm::QtmStreamTarget::default()),
    ]
}

/// How long and from which seed to run a target.
#[derive(Clone, Copy, Debug)]
pub struct Budget {
    /// Inputs to run at most.
    pub inputs: u64,
    /// Wall time to run at most.
    pub time: Duration,
    /// Seed of the random bytes; input `i` of seed `s` is the same on every machine.
    pub seed: u64,
    /// Index of the first input (to replay one input: its index and `inputs = 1`).
    pub first_input: u64,
}

/// The result of a run of one target.
#[derive(Clone, Debug)]
pub struct Report {
    /// The target's name.
    pub name: &'static str,
    /// The counts.
    pub tally: Tally,
    /// Inputs that panicked.
    pub panics: u64,
    /// Inputs that broke a check.
    pub violations: u64,
    /// The first few violations, with the input to replay.
    pub first_violations: Vec<String>,
    /// Wall time, s.
    pub elapsed_s: f64,
}

impl Report {
    /// Inputs per second.
    pub fn inputs_per_s(&self) -> f64 {
        self.tally.inputs as f64 / self.elapsed_s.max(1e-9)
    }

    /// Whether no input panicked, broke a check or allocated.
    pub fn clean(&self) -> bool {
        self.panics == 0 && self.violations == 0 && self.tally.allocations == 0
    }
}

/// Violations kept in a report.
const KEPT_VIOLATIONS: usize = 5;

/// Runs `target` on `budget.inputs` seeded random inputs, or until `budget.time` has passed.
pub fn run(target: &mut dyn FuzzTarget, budget: Budget) -> Report {
    let mut bytes = vec![0u8; target.input_bytes()];
    let mut tally = Tally::default();
    let (mut panics, mut violations, mut first_violations) = (0, 0, Vec::new());
    let started = Instant::now();
    for index in budget.first_input..budget.first_input.saturating_add(budget.inputs) {
        // Checking the clock every 64 inputs keeps it out of the figures.
        if index % 64 == 0 && started.elapsed() > budget.time {
            break;
        }
        input_bytes(budget.seed, index, &mut bytes);
        let mut input = Unstructured::new(&bytes);
        tally.inputs += 1;
        let outcome = catch_unwind(AssertUnwindSafe(|| target.run_one(&mut input, &mut tally)));
        let failure = match outcome {
            Ok(Ok(())) => continue,
            Ok(Err(violation)) => {
                violations += 1;
                violation
            }
            Err(_) => {
                panics += 1;
                "panicked".to_string()
            }
        };
        if first_violations.len() < KEPT_VIOLATIONS {
            first_violations.push(format!(
                "{} seed {} input {}: {failure}",
                target.name(),
                budget.seed,
                index
            ));
        }
    }
    Report {
        name: target.name(),
        tally,
        panics,
        violations,
        first_violations,
        elapsed_s: started.elapsed().as_secs_f64(),
    }
}

/// The random bytes of input `index` of `seed` (each input seeded on its own, so one can be
/// replayed without the others).
fn input_bytes(seed: u64, index: u64, out: &mut [u8]) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ index.wrapping_mul(0x9e37_79b9_7f4a_7c15));
    rng.fill_bytes(out);
}

/// `Err(violation)` unless `condition`; the message is built only on failure.
pub fn ensure(condition: bool, violation: impl FnOnce() -> String) -> Result<(), Violation> {
    if condition {
        Ok(())
    } else {
        Err(violation())
    }
}

/// Runs `decode` under the counting allocator, adding its allocations to `tally`.
pub fn counted<T>(tally: &mut Tally, decode: impl FnOnce() -> T) -> T {
    let mut result = None;
    tally.allocations += counting_allocator::allocations_during(|| result = Some(decode()));
    result.expect("the closure ran")
}
