//! The fixed-rate schedule (absolute deadlines) and the real-time requests of the loop thread
//! (SCHED_FIFO, locked memory), each reported as granted or refused with its errno.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use crate::time::clock::{monotonic_now_ns, sleep_until_ns};

/// What the loop thread asks of the OS. Refusals are reported, never fatal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RealtimeRequest {
    /// Run the loop thread under `SCHED_FIFO` at this priority (1…99), `None` = leave the
    /// scheduler alone.
    pub fifo_priority: Option<i32>,
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)`: no page fault on the loop's memory (released when the
    /// run ends).
    pub lock_memory: bool,
}

impl Default for RealtimeRequest {
    /// Ask for both: SCHED_FIFO at priority 80 and locked memory.
    fn default() -> Self {
        Self { fifo_priority: Some(80), lock_memory: true }
    }
}

impl RealtimeRequest {
    /// Ask for nothing (e.g. tests on a shared machine).
    pub const NONE: RealtimeRequest = RealtimeRequest { fifo_priority: None, lock_memory: false };
}

/// The outcome of one request.
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr)]
#[strum(serialize_all = "snake_case")]
pub enum Grant {
    /// Not asked for.
    NotRequested,
    /// Granted.
    Granted,
    /// Refused by the OS with this errno (e.g. `EPERM` = 1 without `CAP_SYS_NICE` or an
    /// `RLIMIT_RTPRIO`; `ENOMEM` = 12 over `RLIMIT_MEMLOCK`).
    Refused {
        /// The errno.
        errno: i32,
    },
}

impl Grant {
    /// `"not_requested"`, `"granted"` or `"refused"`.
    pub fn name(&self) -> &'static str {
        self.into()
    }
}

impl std::fmt::Display for Grant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Grant::Refused { errno } => {
                write!(f, "refused (errno {errno}: {})", std::io::Error::from_raw_os_error(*errno))
            }
            other => f.write_str(other.name()),
        }
    }
}

/// What the OS gave the loop thread.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RealtimeOutcome {
    /// SCHED_FIFO.
    pub fifo: Grant,
    /// The priority asked for, when asked.
    pub fifo_priority: Option<i32>,
    /// mlockall.
    pub memory_lock: Grant,
}

fn last_errno() -> i32 {
    std::io::Error::last_os_error().raw_os_error().unwrap_or(0)
}

/// Apply `request` to the calling thread (SCHED_FIFO is per thread; mlockall is per process).
pub fn apply_realtime(request: &RealtimeRequest) -> RealtimeOutcome {
    let fifo = match request.fifo_priority {
        None => Grant::NotRequested,
        // SAFETY: pthread_self() is the calling thread, alive for the call.
        Some(priority) => unsafe { set_thread_fifo(libc::pthread_self(), priority) },
    };
    let memory_lock = if request.lock_memory {
        // SAFETY: plain system call with constant flags.
        if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
            Grant::Granted
        } else {
            Grant::Refused { errno: last_errno() }
        }
    } else {
        Grant::NotRequested
    };
    RealtimeOutcome { fifo, fifo_priority: request.fifo_priority, memory_lock }
}

/// Put `thread` under `SCHED_FIFO` at `priority` (1…99).
///
/// # Safety
/// `thread` must be a live thread of this process for the call's duration.
pub unsafe fn set_thread_fifo(thread: libc::pthread_t, priority: i32) -> Grant {
    let param = libc::sched_param { sched_priority: priority };
    // SAFETY: `thread` is live (the caller's promise); `param` is a valid sched_param.
    let rc = unsafe { libc::pthread_setschedparam(thread, libc::SCHED_FIFO, &param) };
    // pthread functions return the error number instead of setting errno.
    if rc == 0 {
        Grant::Granted
    } else {
        Grant::Refused { errno: rc }
    }
}

/// Undo what [`apply_realtime`] was granted: back to `SCHED_OTHER`, memory unlocked.
pub fn release_realtime(outcome: &RealtimeOutcome) {
    if outcome.fifo == Grant::Granted {
        let param = libc::sched_param { sched_priority: 0 };
        // SAFETY: as in apply_realtime.
        unsafe {
            libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_OTHER, &param);
        }
    }
    if outcome.memory_lock == Grant::Granted {
        // SAFETY: plain system call.
        unsafe {
            libc::munlockall();
        }
    }
}

/// One wake-up of the schedule.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Wake {
    /// The deadline this tick was due at, ns (CLOCK_MONOTONIC).
    pub deadline_ns: u64,
    /// When the thread actually woke, ns (`>= deadline_ns`).
    pub woke_ns: u64,
    /// Deadlines skipped because the previous tick ended after them (0 normally).
    pub skipped: u64,
}

/// A fixed-rate schedule on absolute deadlines: tick `k` is due at `start + k · period`, so
/// lateness never accumulates. A tick that ends after the next deadline is an overrun: the next
/// tick then runs at once, and deadlines that have wholly passed are skipped (counted) rather
/// than run back to back.
///
/// With a spin margin (`with_spin_ns`), [`wait`](Self::wait) sleeps until `margin` before the
/// deadline and busy-waits on the clock for the rest: the OS timer's wake-up latency (on a
/// virtual machine, the halted vCPU's wake-up: hundreds of µs) is absorbed by the margin, at the
/// cost of up to `margin / period` of one CPU.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FixedRate {
    period_ns: u64,
    next_deadline_ns: u64,
    spin_ns: u64,
}

impl FixedRate {
    /// A schedule of `period_ns` (> 0) whose first tick is due now; no spin margin.
    pub fn start_now(period_ns: u64) -> Self {
        Self { period_ns: period_ns.max(1), next_deadline_ns: monotonic_now_ns(), spin_ns: 0 }
    }

    /// The same schedule waking `spin_ns` before each deadline and spinning to it (clamped below
    /// the period).
    pub fn with_spin_ns(self, spin_ns: u64) -> Self {
        Self { spin_ns: spin_ns.min(self.period_ns - 1), ..self }
    }

    /// The spin margin, ns.
    pub fn spin_ns(&self) -> u64 {
        self.spin_ns
    }

    /// The period, ns.
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// The deadline of the next tick, ns.
    pub fn next_deadline_ns(&self) -> u64 {
        self.next_deadline_ns
    }

    /// Sleep until the next deadline (at once if it has passed) and advance the schedule.
    pub fn wait(&mut self) -> Wake {
        loop {
            let now_ns = monotonic_now_ns();
            if let Some(wake) = self.poll(now_ns) {
                return wake;
            }
            let wake_ns = self.next_deadline_ns.saturating_sub(self.spin_ns);
            if now_ns < wake_ns {
                sleep_until_ns(wake_ns);
            } else {
                std::hint::spin_loop();
            }
        }
    }

    /// Without sleeping: when the next deadline has passed at `now_ns` (CLOCK_MONOTONIC), advance
    /// the schedule and return the tick's wake-up (for a loop that waits on something else, e.g.
    /// `ppoll` on a socket, until [`next_deadline_ns`](Self::next_deadline_ns)); else `None`.
    pub fn poll(&mut self, now_ns: u64) -> Option<Wake> {
        let mut deadline = self.next_deadline_ns;
        if now_ns < deadline {
            return None;
        }
        let mut skipped = 0;
        if now_ns >= deadline + self.period_ns {
            // Whole periods have passed: run now, on the latest passed deadline.
            skipped = (now_ns - deadline) / self.period_ns;
            deadline += skipped * self.period_ns;
        }
        self.next_deadline_ns = deadline + self.period_ns;
        Some(Wake { deadline_ns: deadline, woke_ns: now_ns, skipped })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deadlines_are_absolute_and_late_ticks_skip_whole_periods() {
        let period = 1_000_000;
        let mut schedule = FixedRate::start_now(period);
        let first = schedule.wait();
        let second = schedule.wait();
        // A loaded machine may wake us a whole period late: then that period is skipped.
        assert_eq!(second.deadline_ns, first.deadline_ns + (1 + second.skipped) * period);
        assert!(second.woke_ns >= second.deadline_ns);
        // Busy for 3.5 periods: the next wait runs at once on the latest passed deadline.
        sleep_until_ns(second.deadline_ns + 3 * period + period / 2);
        let late = schedule.wait();
        assert!(late.skipped >= 2, "{late:?}");
        assert_eq!((late.deadline_ns - first.deadline_ns) % period, 0);
        assert!(late.woke_ns >= late.deadline_ns);
    }

    #[test]
    fn a_spin_margin_keeps_the_deadlines_and_is_clamped_below_the_period() {
        let period = 1_000_000;
        let mut schedule = FixedRate::start_now(period).with_spin_ns(300_000);
        assert_eq!(schedule.spin_ns(), 300_000);
        let mut previous = schedule.wait();
        for _ in 0..20 {
            let wake = schedule.wait();
            // Never early, and on the grid: one period on, plus whole periods skipped when a
            // loaded machine woke us more than a period late.
            assert_eq!(wake.deadline_ns, previous.deadline_ns + (1 + wake.skipped) * period);
            assert!(wake.woke_ns >= wake.deadline_ns, "{wake:?}");
            previous = wake;
        }
        assert_eq!(FixedRate::start_now(period).with_spin_ns(5 * period).spin_ns(), period - 1);
    }

    #[test]
    fn refusals_carry_the_errno_and_are_not_fatal() {
        let outcome = apply_realtime(&RealtimeRequest::NONE);
        assert_eq!(outcome.fifo, Grant::NotRequested);
        assert_eq!(outcome.memory_lock, Grant::NotRequested);
        // An invalid priority is refused by every kernel (EINVAL), whatever the privileges.
        let outcome = apply_realtime(&RealtimeRequest { fifo_priority: Some(1000), lock_memory: false });
        assert_eq!(outcome.fifo, Grant::Refused { errno: libc::EINVAL });
        assert!(outcome.fifo.to_string().contains("errno 22"), "{}", outcome.fifo);
        release_realtime(&outcome);
    }
}
