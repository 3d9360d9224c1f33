//! The monotonic clock and absolute-deadline sleep of the loop (`CLOCK_MONOTONIC`,
//! `clock_nanosleep(TIMER_ABSTIME)`).
//!
//! Times are `u64` nanoseconds of `CLOCK_MONOTONIC` (since an arbitrary origin, typically boot):
//! cheap to read, never going back, and the clock the kernel's absolute sleep uses, so a
//! deadline computed by adding periods never drifts.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

/// Nanoseconds per second.
pub const NANOS_PER_SECOND: u64 = 1_000_000_000;

/// `CLOCK_MONOTONIC` now, ns.
#[inline]
pub fn monotonic_now_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC is always supported on Linux.
    unsafe {
        libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts);
    }
    ts.tv_sec as u64 * NANOS_PER_SECOND + ts.tv_nsec as u64
}

/// Sleep until `CLOCK_MONOTONIC` reaches `deadline_ns` (absolute, ns); returns at once when it
/// has passed. Interrupted sleeps (`EINTR`, e.g. by Ctrl-C's handler) are resumed towards the same
/// deadline, so a signal never shortens a period.
#[inline]
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / NANOS_PER_SECOND) as libc::time_t,
        tv_nsec: (deadline_ns % NANOS_PER_SECOND) as libc::c_long,
    };
    loop {
        // SAFETY: `ts` is a valid timespec; the remainder pointer may be null with TIMER_ABSTIME.
        let rc = unsafe {
            libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &ts, std::ptr::null_mut())
        };
        if rc != libc::EINTR {
            return;
        }
    }
}

/// Seconds as nanoseconds, rounded; negative or non-finite → 0.
#[inline]
pub fn seconds_to_ns(seconds: f64) -> u64 {
    if seconds.is_finite() && seconds > 0.0 {
        (seconds * NANOS_PER_SECOND as f64).round() as u64
    } else {
        0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_clock_is_monotonic_and_the_sleep_reaches_its_deadline() {
        let start = monotonic_now_ns();
        let deadline = start + 2_000_000;
        sleep_until_ns(deadline);
        let woke = monotonic_now_ns();
        assert!(woke >= deadline, "woke {} ns early", deadline - woke);
        // A deadline in the past returns at once.
        sleep_until_ns(start);
        assert!(monotonic_now_ns() >= woke);
        assert_eq!(seconds_to_ns(1e-3), 1_000_000);
        assert_eq!(seconds_to_ns(-1.0), 0);
        assert_eq!(seconds_to_ns(f64::NAN), 0);
    }
}
