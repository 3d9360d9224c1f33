//! Overruns explained: for every tick whose work ended more than [`OVERRUN_EXPLAIN_THRESHOLD_NS`]
//! after the next deadline, what the loop saw over the tick and the wait before it — the tick's
//! own work, the thread's run delay (preempted), the time the host took (steal), page faults,
//! context switches, the logger's backlog — and the cause named from them. Fixed size: the counts
//! of every such overrun by cause, and a table of the [`OVERRUN_TABLE_LEN`] largest.
//!
//! **The window** runs from the previous tick's end `e_prev` to this tick's end `e`; over it the
//! loop planned to sleep `s = max(0, (deadline − spin) − e_prev)`. With the counters' deltas over
//! it ([`ThreadCounters`]: CPU `c`, run delay `r`) and the exchange's wall time `x`, the time the
//! tick waited for the actuators is at least `w = max(0, x − c − r)`:
//! - *compute* `= max(0, c − spin) + w`: the tick's own work, the actuators' reply included (and
//!   with it a late wake-up from the exchange's wait: the counters cannot tell a reply that came
//!   late from a kernel that woke the loop late; `exchange_ns` shows how long it took);
//! - *preempted* `= r`: runnable, waiting for a CPU another thread had;
//! - *host* `= window − s − c − r − w` (at least 0): neither running, nor waiting in this kernel's
//!   run queue, nor sleeping or waiting by its own choice — the time the hypervisor did not run the
//!   virtual CPU (steal; with `CONFIG_PARAVIRT_TIME_ACCOUNTING` a stolen interval is not counted as
//!   the thread's CPU time) or a fault's I/O.
//!
//! **The cause**, in this order: `page_fault` when a major fault happened in the window; else the
//! largest of `steal` (host), `preempted`, `compute` when it is at least half the overrun; else
//! `logger_backlog` when the telemetry ring was at least half full; else `unknown`. The machine's
//! steal time from `/proc/stat` over the window (`vm_steal_ns`, 10 ms resolution) is reported
//! beside it.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use crate::time::host_counters::ThreadCounters;
use strum::VariantArray;

/// Overruns longer than this are explained and counted by cause, ns (2 ms).
pub const OVERRUN_EXPLAIN_THRESHOLD_NS: u64 = 2_000_000;
/// The largest this many explained overruns are kept.
pub const OVERRUN_TABLE_LEN: usize = 16;
/// Upper edges of the overrun histogram's buckets, ns (every overrun, explained or not; the last
/// bucket holds what is above the last edge).
pub const OVERRUN_HISTOGRAM_EDGES_NS: [u64; 6] =
    [500_000, 1_000_000, 2_000_000, 5_000_000, 10_000_000, 20_000_000];

/// Why a tick overran.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, strum::IntoStaticStr, strum::VariantArray)]
#[strum(serialize_all = "snake_case")]
pub enum OverrunCause {
    /// The host did not run the loop's virtual CPU (steal time).
    Steal,
    /// A major page fault.
    PageFault,
    /// Another thread had the CPU while the loop was runnable.
    Preempted,
    /// The tick's own work (CPU, the actuators' reply) took the time.
    Compute,
    /// Nothing above, and the logger was behind (its ring at least half full).
    LoggerBacklog,
    /// None of the above.
    Unknown,
}

impl OverrunCause {
    /// Stable snake-case name.
    pub fn name(self) -> &'static str {
        self.into()
    }

    fn index(self) -> usize {
        OverrunCause::VARIANTS.iter().position(|c| *c == self).unwrap_or(OverrunCause::VARIANTS.len() - 1)
    }
}

/// One explained overrun (durations in ns over its window, see the module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OverrunRecord {
    /// The tick.
    pub tick: u64,
    /// How long after the next deadline the tick's work ended.
    pub overrun_ns: u64,
    /// Wake-up after the deadline.
    pub lateness_ns: u64,
    /// The tick's own work: CPU beyond the spin, and the wait for the actuators' reply.
    pub compute_ns: u64,
    /// The thread's CPU time.
    pub cpu_ns: u64,
    /// Wall time of the actuator exchange (a late wake-up from its wait included).
    pub exchange_ns: u64,
    /// Waiting runnable for a CPU.
    pub run_delay_ns: u64,
    /// Neither running, nor queued, nor waiting by choice: the host's.
    pub host_ns: u64,
    /// The machine's steal time in `/proc/stat` over the window (all CPUs, 10 ms resolution).
    pub vm_steal_ns: u64,
    /// Minor page faults.
    pub minor_faults: u64,
    /// Major page faults.
    pub major_faults: u64,
    /// Voluntary context switches.
    pub voluntary_switches: u64,
    /// Involuntary context switches.
    pub involuntary_switches: u64,
    /// Telemetry items waiting for the logger at the tick's end.
    pub logger_backlog: u64,
    /// The cause named from the above.
    pub cause: OverrunCause,
}

/// What one tick saw, to be judged by [`OverrunLog::account`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TickWindow {
    /// The tick.
    pub tick: u64,
    /// Its deadline, ns.
    pub deadline_ns: u64,
    /// When it woke, ns.
    pub woke_ns: u64,
    /// When its work ended, ns.
    pub end_ns: u64,
    /// When the previous tick's work ended, ns (the window's start).
    pub previous_end_ns: u64,
    /// The schedule's spin margin, ns.
    pub spin_ns: u64,
    /// Wall time of the actuator exchange, ns.
    pub exchange_ns: u64,
    /// The thread's counters over the window.
    pub counters: ThreadCounters,
    /// The machine's steal over the window, ns.
    pub vm_steal_ns: u64,
    /// Telemetry items waiting for the logger.
    pub logger_backlog: u64,
    /// The telemetry ring's capacity, items.
    pub logger_capacity: u64,
}

/// The explained overruns of a run: counts by cause, the largest kept.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OverrunSummary {
    /// Overruns longer than this were explained, ns.
    pub threshold_ns: u64,
    /// How many.
    pub count: u64,
    /// How many of each cause, in the order of the causes' declaration ([`OverrunCause::VARIANTS`](strum::VariantArray::VARIANTS)) (they sum to `count`).
    pub by_cause: [u64; 6],
    /// The largest, largest first (`None` past `count`).
    pub largest: [Option<OverrunRecord>; OVERRUN_TABLE_LEN],
    /// Whether the thread's run delay was available (without it, preemption reads as host time).
    pub run_delay_available: bool,
    /// Every overrun by size: bucket `i` counts those up to [`OVERRUN_HISTOGRAM_EDGES_NS`]`[i]`
    /// (above the previous edge), the last those above the last edge.
    pub histogram: [u64; 7],
}

/// The accounting, fixed size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OverrunLog {
    period_ns: u64,
    summary: OverrunSummary,
}

/// The cause of an overrun of `record`'s figures (the module doc's rule).
pub fn name_cause(record: &OverrunRecord, backlog_half_full: bool) -> OverrunCause {
    if record.major_faults > 0 {
        return OverrunCause::PageFault;
    }
    let candidates = [
        (OverrunCause::Steal, record.host_ns),
        (OverrunCause::Preempted, record.run_delay_ns),
        (OverrunCause::Compute, record.compute_ns),
    ];
    let (cause, ns) = candidates.iter().fold(candidates[0], |best, c| if c.1 > best.1 { *c } else { best });
    if 2 * ns >= record.overrun_ns {
        cause
    } else if backlog_half_full {
        OverrunCause::LoggerBacklog
    } else {
        OverrunCause::Unknown
    }
}

impl OverrunLog {
    /// The accounting of a loop of `period_ns`.
    pub fn new(period_ns: u64, run_delay_available: bool) -> Self {
        let summary = OverrunSummary {
            threshold_ns: OVERRUN_EXPLAIN_THRESHOLD_NS,
            count: 0,
            by_cause: [0; 6],
            largest: [None; OVERRUN_TABLE_LEN],
            run_delay_available,
            histogram: [0; 7],
        };
        Self { period_ns, summary }
    }

    /// Judge one tick; an overrun above the threshold is counted and, when among the largest,
    /// kept. Returns its record.
    pub fn account(&mut self, w: &TickWindow) -> Option<OverrunRecord> {
        let overrun_ns = w.end_ns.checked_sub(w.deadline_ns + self.period_ns).filter(|ns| *ns > 0)?;
        let bucket = OVERRUN_HISTOGRAM_EDGES_NS.iter().position(|edge| overrun_ns <= *edge);
        self.summary.histogram[bucket.unwrap_or(OVERRUN_HISTOGRAM_EDGES_NS.len())] += 1;
        if overrun_ns <= self.summary.threshold_ns {
            return None;
        }
        let c = &w.counters;
        let window_ns = w.end_ns.saturating_sub(w.previous_end_ns);
        let sleep_ns = w.deadline_ns.saturating_sub(w.spin_ns).saturating_sub(w.previous_end_ns);
        let exchange_wait_ns = w.exchange_ns.saturating_sub(c.cpu_ns + c.run_delay_ns);
        let host_ns = window_ns
            .saturating_sub(sleep_ns)
            .saturating_sub(c.cpu_ns)
            .saturating_sub(c.run_delay_ns)
            .saturating_sub(exchange_wait_ns);
        let mut record = OverrunRecord {
            tick: w.tick,
            overrun_ns,
            lateness_ns: w.woke_ns.saturating_sub(w.deadline_ns),
            compute_ns: c.cpu_ns.saturating_sub(w.spin_ns) + exchange_wait_ns,
            cpu_ns: c.cpu_ns,
            exchange_ns: w.exchange_ns,
            run_delay_ns: c.run_delay_ns,
            host_ns,
            vm_steal_ns: w.vm_steal_ns,
            minor_faults: c.minor_faults,
            major_faults: c.major_faults,
            voluntary_switches: c.voluntary_switches,
            involuntary_switches: c.involuntary_switches,
            logger_backlog: w.logger_backlog,
            cause: OverrunCause::Unknown,
        };
        record.cause =
            name_cause(&record, 2 * w.logger_backlog >= w.logger_capacity && w.logger_capacity > 0);
        let summary = &mut self.summary;
        summary.count += 1;
        summary.by_cause[record.cause.index()] += 1;
        // Insert into the table of the largest, largest first.
        let position = summary.largest.iter().position(|r| r.is_none_or(|r| r.overrun_ns < overrun_ns));
        if let Some(at) = position {
            summary.largest.copy_within(at..OVERRUN_TABLE_LEN - 1, at + 1);
            summary.largest[at] = Some(record);
        }
        Some(record)
    }

    /// The accounting so far.
    pub fn summary(&self) -> OverrunSummary {
        self.summary
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: u64 = 1_000_000;

    fn window(
        tick: u64,
        end_after_deadline_ns: u64,
        counters: ThreadCounters,
        exchange_ns: u64,
    ) -> TickWindow {
        let deadline_ns = 100 * T + tick * T;
        TickWindow {
            tick,
            deadline_ns,
            woke_ns: deadline_ns,
            end_ns: deadline_ns + end_after_deadline_ns,
            previous_end_ns: deadline_ns - T + 50_000,
            spin_ns: 200_000,
            exchange_ns,
            counters,
            vm_steal_ns: 0,
            logger_backlog: 0,
            logger_capacity: 8192,
        }
    }

    #[test]
    fn each_cause_from_its_counters() {
        let mut log = OverrunLog::new(T, true);
        let base = ThreadCounters { cpu_ns: 250_000, ..ThreadCounters::default() };
        // On time: nothing.
        assert_eq!(log.account(&window(0, 500_000, base, 100_000)), None);
        // 1.5 ms late: an overrun, but below the threshold.
        assert_eq!(log.account(&window(1, 2_500_000, base, 100_000)), None);
        // 5 ms of CPU in the tick.
        let cpu = ThreadCounters { cpu_ns: 5_200_000, ..base };
        assert_eq!(log.account(&window(2, 5_300_000, cpu, 50_000)).unwrap().cause, OverrunCause::Compute);
        // 4 ms waiting for a CPU.
        let queued = ThreadCounters { run_delay_ns: 4_000_000, involuntary_switches: 1, ..base };
        assert_eq!(
            log.account(&window(3, 4_300_000, queued, 50_000)).unwrap().cause,
            OverrunCause::Preempted
        );
        // 6 ms that nothing in the guest accounts for.
        let stolen = log.account(&window(4, 6_300_000, base, 50_000)).unwrap();
        assert_eq!(stolen.cause, OverrunCause::Steal);
        assert!(stolen.host_ns > 5_000_000 && stolen.overrun_ns == 5_300_000, "{stolen:?}");
        // A major fault wins.
        let faulted = ThreadCounters { major_faults: 1, ..base };
        assert_eq!(
            log.account(&window(5, 6_300_000, faulted, 50_000)).unwrap().cause,
            OverrunCause::PageFault
        );
        // Spread over everything, nothing at half: the logger's backlog if it was behind, else unknown.
        let spread = ThreadCounters { cpu_ns: 1_800_000, run_delay_ns: 1_800_000, ..base };
        let mut w = window(6, 5_000_000, spread, 3_600_000);
        w.previous_end_ns = w.deadline_ns - 100_000;
        let unknown = log.account(&w).unwrap();
        assert_eq!(unknown.cause, OverrunCause::Unknown, "{unknown:?}");
        w.logger_backlog = 5000;
        assert_eq!(log.account(&w).unwrap().cause, OverrunCause::LoggerBacklog);
        let summary = log.summary();
        assert_eq!(summary.count, 6);
        assert_eq!(summary.by_cause.iter().sum::<u64>(), summary.count);
        assert_eq!(summary.by_cause, [1; 6]);
        // Every overrun by size: 1.5 ms, 3.3, 4.0 (twice), 4.3, 5.3 and 5.3 ms.
        assert_eq!(summary.histogram, [0, 0, 1, 4, 2, 0, 0]);
        // The table: largest first.
        let overruns: Vec<u64> = summary.largest.iter().flatten().map(|r| r.overrun_ns).collect();
        assert_eq!(overruns.len(), 6);
        assert!(overruns.windows(2).all(|w| w[0] >= w[1]), "{overruns:?}");
    }

    #[test]
    fn the_table_keeps_the_largest() {
        let mut log = OverrunLog::new(T, true);
        for k in 0..40 {
            let late = 2_100_000 + (k * 7919 % 40) * 100_000;
            log.account(&window(k, T + late, ThreadCounters::default(), 0));
        }
        let summary = log.summary();
        assert_eq!(summary.count, 40);
        let kept: Vec<u64> = summary.largest.iter().flatten().map(|r| r.overrun_ns).collect();
        let expected: Vec<u64> =
            (0..OVERRUN_TABLE_LEN as u64).map(|i| 2_100_000 + (39 - i) * 100_000).collect();
        assert_eq!(kept, expected);
    }
}
