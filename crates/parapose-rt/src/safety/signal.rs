//! Stop requests: one atomic the loop reads every tick ([`StopRequest`]), set from any thread or
//! from a signal handler, carrying the stop code the run ends with (`stop_requested` for Ctrl-C
//! and a caller's stop, `termination_signal` for SIGTERM and SIGHUP). The first request wins: a
//! second signal during the controlled stop changes nothing (the stop runs to its safe state).
//!
//! [`install_stop_signals`] routes SIGINT, SIGTERM and SIGHUP of the whole process into one
//! static request, for Rust programs; the Python package installs its own handlers (Python's
//! signal module owns the process's handlers there) and calls `RuntimeRun.stop(code)`.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use std::sync::atomic::{AtomicU16, Ordering};

use crate::safety::stop::StopCode;

/// "No request" in the atomic: the number of [`StopCode::Finished`], which is never requested.
const NONE: u16 = StopCode::Finished as u16;

/// A stop request: none, or the code the run is to stop with. Lock-free, async-signal-safe.
#[derive(Debug)]
pub struct StopRequest(AtomicU16);

impl Default for StopRequest {
    fn default() -> Self {
        Self::new()
    }
}

impl StopRequest {
    /// No request yet.
    pub const fn new() -> Self {
        Self(AtomicU16::new(NONE))
    }

    /// Ask for a controlled stop with `code`; `true` when this was the first request (a later
    /// one keeps the first code). [`StopCode::Finished`] is not a request and is ignored.
    pub fn request(&self, code: StopCode) -> bool {
        if code == StopCode::Finished {
            return false;
        }
        self.0.compare_exchange(NONE, code.number(), Ordering::SeqCst, Ordering::SeqCst).is_ok()
    }

    /// The requested code, if any (one atomic load: the tick calls it).
    #[inline]
    pub fn requested(&self) -> Option<StopCode> {
        match self.0.load(Ordering::Relaxed) {
            NONE => None,
            number => StopCode::from_number(number),
        }
    }
}

/// The stop code a signal asks for: SIGINT → `stop_requested`, SIGTERM and SIGHUP →
/// `termination_signal`; `None` for the others.
pub fn stop_code_of_signal(signal: libc::c_int) -> Option<StopCode> {
    match signal {
        libc::SIGINT => Some(StopCode::StopRequested),
        libc::SIGTERM | libc::SIGHUP => Some(StopCode::TerminationSignal),
        _ => None,
    }
}

static SIGNAL_STOP: StopRequest = StopRequest::new();

extern "C" fn on_stop_signal(signal: libc::c_int) {
    // Only a compare-exchange on an atomic: async-signal-safe.
    if let Some(code) = stop_code_of_signal(signal) {
        SIGNAL_STOP.request(code);
    }
}

/// Route SIGINT, SIGTERM and SIGHUP into one process-wide [`StopRequest`] (once is enough, again
/// is harmless) and return it, for [`RunOptions::stop_request`](crate::RunOptions). None of the
/// three kills the process any more: the run ends in its controlled stop (~0.2 s) and the program
/// decides what to do next.
pub fn install_stop_signals() -> &'static StopRequest {
    let handler = on_stop_signal as extern "C" fn(libc::c_int);
    for signal in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        // SAFETY: a zeroed sigaction is valid; the handler only touches an atomic
        // (async-signal-safe); SA_RESTART resumes the other threads' interrupted system calls.
        unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = handler as libc::sighandler_t;
            action.sa_flags = libc::SA_RESTART;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(signal, &action, std::ptr::null_mut());
        }
    }
    &SIGNAL_STOP
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_request_wins() {
        let request = StopRequest::new();
        assert_eq!(request.requested(), None);
        assert!(!request.request(StopCode::Finished));
        assert_eq!(request.requested(), None);
        assert!(request.request(StopCode::TerminationSignal));
        assert!(!request.request(StopCode::StopRequested));
        assert_eq!(request.requested(), Some(StopCode::TerminationSignal));
    }

    #[test]
    fn signals_map_to_their_codes() {
        assert_eq!(stop_code_of_signal(libc::SIGINT), Some(StopCode::StopRequested));
        assert_eq!(stop_code_of_signal(libc::SIGTERM), Some(StopCode::TerminationSignal));
        assert_eq!(stop_code_of_signal(libc::SIGHUP), Some(StopCode::TerminationSignal));
        assert_eq!(stop_code_of_signal(libc::SIGUSR1), None);
    }

    #[test]
    fn a_real_sigterm_and_a_second_one_set_the_request_once() {
        let request = install_stop_signals();
        // SAFETY: raising a signal whose handler was installed above.
        unsafe {
            libc::raise(libc::SIGTERM);
            libc::raise(libc::SIGINT);
        }
        assert_eq!(request.requested(), Some(StopCode::TerminationSignal));
    }
}
