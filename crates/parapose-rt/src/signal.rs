//! Ctrl-C as a stop request: SIGINT sets a flag that the loop checks every tick, so the run ends
//! in a controlled stop (code `stop_requested`) and the log is finalised.

use std::sync::atomic::{AtomicBool, Ordering};

static SIGINT_STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_sigint(_signal: libc::c_int) {
    // Only an atomic store: async-signal-safe.
    SIGINT_STOP.store(true, Ordering::SeqCst);
}

/// Install the SIGINT handler (once is enough; again is harmless) and return the flag it sets.
/// A second Ctrl-C does not kill the process either: the controlled stop takes ~0.2 s.
pub fn install_sigint_stop() -> &'static AtomicBool {
    let handler = on_sigint as extern "C" fn(libc::c_int);
    // SAFETY: the handler only stores into an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGINT, handler as libc::sighandler_t);
    }
    &SIGINT_STOP
}
