//! The fuzz harness of the wire-format decoders (`tests/support/fuzz/`), bounded for CI: each
//! decoder gets a few seconds of seeded, structure-aware inputs (the 10⁶-input run is
//! `make fuzz`). Every input is checked against the decoder's oracle and properties; on top,
//! each test checks the inputs reached deep: every refusal reason the decoder can give was
//! seen, and some inputs were accepted.

#[path = "support/fuzz/mod.rs"]
mod fuzz;

use std::time::Duration;

use fuzz::{run, targets, Budget, Report};
use parapose_core::protocol::NatNetError;

/// Inputs per decoder at most, and the time they may take.
const INPUTS: u64 = 200_000;
const TIME: Duration = Duration::from_secs(3);
/// Inputs a decoder must have run within the time for the test to mean something.
const MIN_INPUTS: u64 = 2_000;

fn fuzz(name: &str) -> Report {
    let mut target = targets().into_iter().find(|t| t.name() == name).expect("a target of that name");
    let report =
        run(target.as_mut(), Budget { inputs: INPUTS, time: TIME, seed: 0x5050_465a, first_input: 0 });
    let reasons: Vec<String> =
        report.tally.reasons().map(|(code, count)| format!("{code} {count}")).collect();
    eprintln!(
        "{}: {} inputs ({:.0}/s), {} accepted, refused: {}",
        report.name,
        report.tally.inputs,
        report.inputs_per_s(),
        report.tally.accepted,
        reasons.join(", ")
    );
    assert!(
        report.clean(),
        "{} panics, {} violations, {} allocations; the first:\n{}",
        report.panics,
        report.violations,
        report.tally.allocations,
        report.first_violations.join("\n")
    );
    assert!(report.tally.inputs >= MIN_INPUTS, "only {} inputs in {TIME:?}", report.tally.inputs);
    report
}

/// Asserts that every reason in `reasons` was seen and that something was accepted.
fn assert_reached(report: &Report, reasons: &[&str]) {
    assert!(report.tally.accepted > 0, "nothing accepted: {report:#?}");
    for reason in reasons {
        let seen = report.tally.reasons().any(|(code, _)| code == *reason);
        assert!(seen, "no input refused with {reason}: {report:#?}");
    }
}

/// The envelope's refusals, which every datagram decoder gives.
const ENVELOPE_REASONS: [&str; 5] =
    ["wrong_length", "bad_magic", "unsupported_version", "declared_length", "crc_mismatch"];

#[test]
fn ctrack_stream_decoder_agrees_with_the_oracle_on_fuzzed_streams() {
    let report = fuzz("ctrack_stream");
    assert_reached(&report, &["missing_newline", "malformed_field", "implausible_field"]);
}

#[test]
fn pose_datagram_decoder_agrees_with_the_byte_table_on_fuzzed_datagrams() {
    let report = fuzz("pose_datagram");
    assert_reached(&report, &ENVELOPE_REASONS);
    assert_reached(&report, &["unknown_status", "non_finite", "implausible_field"]);
}

#[test]
fn actuator_command_decoder_agrees_with_the_byte_table_on_fuzzed_datagrams() {
    let report = fuzz("actuator_command");
    assert_reached(&report, &ENVELOPE_REASONS);
    assert_reached(&report, &["unknown_mode", "non_finite"]);
}

#[test]
fn actuator_state_decoder_agrees_with_the_byte_table_on_fuzzed_datagrams() {
    let report = fuzz("actuator_state");
    assert_reached(&report, &ENVELOPE_REASONS);
    assert_reached(&report, &["reserved_flags", "non_finite"]);
}

#[test]
fn setpoint_datagram_decoder_agrees_with_the_byte_table_on_fuzzed_datagrams() {
    let report = fuzz("setpoint_datagram");
    assert_reached(&report, &ENVELOPE_REASONS);
    assert_reached(&report, &["reserved_flags", "non_finite", "implausible_field"]);
}

#[test]
fn every_datagram_decoder_refuses_the_others_datagrams() {
    let report = fuzz("envelope");
    assert_reached(&report, &ENVELOPE_REASONS);
}

#[test]
fn natnet_decoders_refuse_every_malformed_packet_without_panic_or_allocation() {
    let report = fuzz("natnet");
    // Every code of the NatNet error enum (its unit test pins them).
    let codes: Vec<&str> = <NatNetError as strum::VariantArray>::VARIANTS.iter().map(|e| e.code()).collect();
    assert_reached(&report, &codes);
}

#[test]
fn vrpn_stream_decoders_agree_with_the_format_rules_on_fuzzed_streams() {
    let report = fuzz("vrpn_stream");
    // Every refusal a VRPN peer's bytes can get (buffer_too_small is the encoders' only).
    let reasons: Vec<&str> = parapose_core::protocol::VRPN_ERROR_CODES
        .iter()
        .copied()
        .filter(|code| *code != "buffer_too_small")
        .collect();
    assert_reached(&report, &reasons);
}

#[test]
fn dynamixel_stream_decoder_finds_every_packet_and_makes_none_up() {
    let report = fuzz("dynamixel_stream");
    assert_reached(&report, &["crc_mismatch", "declared_length", "bad_stuffing"]);
}

#[test]
fn qtm_rt_decoder_agrees_with_the_layout_on_fuzzed_streams() {
    let report = fuzz("qtm_stream");
    assert_reached(
        &report,
        &[
            "packet_too_short",
            "packet_too_long",
            "unknown_packet_type",
            "truncated_data",
            "truncated_component",
            "component_too_short",
            "body_count_mismatch",
            "duplicate_6d",
            "no_6d_component",
            "trailing_bytes",
            "timestamp_range",
            "partial_nan",
            "non_finite",
            "not_a_rotation",
            "event_length",
            "unknown_event",
            "not_text",
        ],
    );
}
