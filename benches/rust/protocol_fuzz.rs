//! The fuzz run of the wire-format decoders (`make fuzz`): each target of the harness
//! (`crates/parapose-core/tests/support/fuzz/`) on 10⁶ seeded, structure-aware inputs, with
//! inputs/s, accepted and refused counts by reason, panics, violations and the decoders'
//! allocations. Exits 1 if any input panicked, broke a check or allocated.
//!
//! `cargo bench -p parapose-core --bench protocol_fuzz -- [--inputs N] [--seed S] [--first I]
//! [--target NAME]`: `--first I --inputs 1` with the seed of a reported violation replays it.

#[path = "../../crates/parapose-core/tests/support/fuzz/mod.rs"]
mod fuzz;

use std::process::ExitCode;
use std::time::Duration;

use fuzz::{run, targets, Budget};

/// Reads `--name value` from the arguments (cargo bench adds `--bench`, which is ignored).
fn argument(args: &[String], name: &str) -> Option<String> {
    args.iter().position(|arg| arg == name).and_then(|at| args.get(at + 1)).cloned()
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    let number = |name: &str, default: u64| match argument(&args, name) {
        Some(text) => text.parse().unwrap_or_else(|_| panic!("{name} takes a whole number, not {text:?}")),
        None => default,
    };
    let budget = Budget {
        inputs: number("--inputs", 1_000_000),
        time: Duration::MAX,
        seed: number("--seed", 1),
        first_input: number("--first", 0),
    };
    let only = argument(&args, "--target");
    println!(
        "fuzz: {} inputs per decoder, seed {}, from input {}",
        budget.inputs, budget.seed, budget.first_input
    );
    println!("| decoder | inputs | inputs/s | bytes fed | accepted | refused by reason | panics | violations | allocations |");
    println!("|---|---|---|---|---|---|---|---|---|");
    let mut clean = true;
    for mut target in targets() {
        if only.as_deref().is_some_and(|name| name != target.name()) {
            continue;
        }
        let report = run(target.as_mut(), budget);
        let tally = &report.tally;
        let reasons: Vec<String> = tally.reasons().map(|(code, count)| format!("{code} {count}")).collect();
        println!(
            "| {} | {} | {:.0} | {} | {} | {} | {} | {} | {} |",
            report.name,
            tally.inputs,
            report.inputs_per_s(),
            tally.bytes,
            tally.accepted,
            reasons.join(", "),
            report.panics,
            report.violations,
            tally.allocations,
        );
        for violation in &report.first_violations {
            println!("  {violation}");
        }
        clean &= report.clean();
    }
    if clean {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
