//! What the host did to the loop thread, as counters the loop reads at the end of each tick
//! (Linux): the thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`), its time runnable but waiting for a
//! CPU (`run_delay` of `/proc/thread-self/schedstat`, `CONFIG_SCHED_INFO`), its page faults and
//! context switches (`getrusage(RUSAGE_THREAD)`), and the virtual machine's steal time (the
//! `steal` column of `/proc/stat`'s first line, which a [`StealSampler`] side thread reads every
//! [`STEAL_SAMPLE_INTERVAL_NS`] into an atomic: never the tick).
//!
//! Each read is a system call or two and a `pread` of a fixed buffer: no allocation, nothing that
//! blocks (procfs reads do not wait on a device). Their cost per tick is measured by
//! `tests/host_counters.rs`.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::os::unix::fs::FileExt;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;

/// The loop thread's counters at one instant (cumulative since the thread started).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ThreadCounters {
    /// CPU time the thread has run, ns.
    pub cpu_ns: u64,
    /// Time it has waited runnable for a CPU, ns (0 when the kernel does not report it).
    pub run_delay_ns: u64,
    /// Minor page faults (no I/O).
    pub minor_faults: u64,
    /// Major page faults (I/O).
    pub major_faults: u64,
    /// Voluntary context switches (the thread slept or blocked).
    pub voluntary_switches: u64,
    /// Involuntary context switches (it was preempted).
    pub involuntary_switches: u64,
}

impl ThreadCounters {
    /// `self − earlier`, field by field (saturating).
    pub fn since(&self, earlier: &ThreadCounters) -> ThreadCounters {
        ThreadCounters {
            cpu_ns: self.cpu_ns.saturating_sub(earlier.cpu_ns),
            run_delay_ns: self.run_delay_ns.saturating_sub(earlier.run_delay_ns),
            minor_faults: self.minor_faults.saturating_sub(earlier.minor_faults),
            major_faults: self.major_faults.saturating_sub(earlier.major_faults),
            voluntary_switches: self.voluntary_switches.saturating_sub(earlier.voluntary_switches),
            involuntary_switches: self.involuntary_switches.saturating_sub(earlier.involuntary_switches),
        }
    }
}

/// Reads the calling thread's [`ThreadCounters`]; made on the thread it reads.
#[derive(Debug)]
pub struct ThreadCounterReader {
    schedstat: Option<File>,
}

/// Parse the second field (`run_delay`, ns) of a schedstat line (`"cpu_ns run_delay_ns slices"`).
fn schedstat_run_delay_ns(text: &[u8]) -> Option<u64> {
    let mut fields = text.split(|b| b.is_ascii_whitespace()).filter(|f| !f.is_empty());
    fields.next()?;
    parse_u64(fields.next()?)
}

fn parse_u64(digits: &[u8]) -> Option<u64> {
    if digits.is_empty() {
        return None;
    }
    digits.iter().try_fold(0u64, |n, &b| {
        b.is_ascii_digit().then_some(())?;
        n.checked_mul(10)?.checked_add(u64::from(b - b'0'))
    })
}

impl ThreadCounterReader {
    /// A reader of the calling thread (opens `/proc/thread-self/schedstat` once; without it the
    /// run delay reads 0).
    pub fn for_this_thread() -> Self {
        Self { schedstat: File::open("/proc/thread-self/schedstat").ok() }
    }

    /// Whether the run delay is available.
    pub fn has_run_delay(&self) -> bool {
        self.schedstat.is_some()
    }

    /// The counters now (a field the OS refuses reads 0).
    pub fn read(&self) -> ThreadCounters {
        let mut counters = ThreadCounters::default();
        let mut time = libc::timespec { tv_sec: 0, tv_nsec: 0 };
        // SAFETY: a valid clock id and a valid out-pointer.
        if unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut time) } == 0 {
            counters.cpu_ns = (time.tv_sec as u64).saturating_mul(1_000_000_000) + time.tv_nsec as u64;
        }
        // SAFETY: `rusage` is plain data, zero is a valid value, and the pointer is valid.
        let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
        // SAFETY: RUSAGE_THREAD with a valid out-pointer.
        if unsafe { libc::getrusage(libc::RUSAGE_THREAD, &mut usage) } == 0 {
            counters.minor_faults = usage.ru_minflt as u64;
            counters.major_faults = usage.ru_majflt as u64;
            counters.voluntary_switches = usage.ru_nvcsw as u64;
            counters.involuntary_switches = usage.ru_nivcsw as u64;
        }
        if let Some(file) = &self.schedstat {
            let mut buffer = [0u8; 96];
            if let Ok(n) = file.read_at(&mut buffer, 0) {
                counters.run_delay_ns = schedstat_run_delay_ns(&buffer[..n]).unwrap_or(0);
            }
        }
        counters
    }
}

/// How often the [`StealSampler`] reads `/proc/stat`, ns (5 ms; the kernel's own resolution of the
/// figure is 1/`USER_HZ`, 10 ms, accumulated over every CPU).
pub const STEAL_SAMPLE_INTERVAL_NS: u64 = 5_000_000;

/// The steal time of all CPUs in `/proc/stat`'s first line (`cpu user nice system idle iowait irq
/// softirq steal …`), clock ticks.
fn proc_stat_steal_ticks(text: &[u8]) -> Option<u64> {
    let line = text.split(|&b| b == b'\n').next()?;
    let mut fields = line.split(|b| b.is_ascii_whitespace()).filter(|f| !f.is_empty());
    (fields.next()? == b"cpu").then_some(())?;
    parse_u64(fields.nth(7)?)
}

/// A side thread that publishes the machine's cumulative steal time, ns, into an atomic.
#[derive(Debug)]
pub struct StealSampler {
    steal_ns: Arc<AtomicU64>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl StealSampler {
    /// Start sampling (`None` when `/proc/stat` cannot be read or the thread not started: steal
    /// then reads as 0).
    pub fn spawn() -> Option<Self> {
        let mut file = File::open("/proc/stat").ok()?;
        // SAFETY: sysconf with a valid name.
        let ticks_per_s = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
        let ns_per_tick = if ticks_per_s > 0 { 1_000_000_000 / ticks_per_s as u64 } else { 10_000_000 };
        let read = move |file: &mut File| -> Option<u64> {
            let mut buffer = [0u8; 256];
            file.seek(SeekFrom::Start(0)).ok()?;
            let n = file.read(&mut buffer).ok()?;
            proc_stat_steal_ticks(&buffer[..n]).map(|ticks| ticks.saturating_mul(ns_per_tick))
        };
        let first = read(&mut file)?;
        let steal_ns = Arc::new(AtomicU64::new(first));
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let (steal_ns, stop) = (steal_ns.clone(), stop.clone());
            std::thread::Builder::new()
                .name("parapose-steal".into())
                .spawn(move || {
                    while !stop.load(Ordering::Relaxed) {
                        if let Some(value) = read(&mut file) {
                            steal_ns.store(value, Ordering::Relaxed);
                        }
                        std::thread::sleep(std::time::Duration::from_nanos(STEAL_SAMPLE_INTERVAL_NS));
                    }
                })
                .ok()?
        };
        Some(Self { steal_ns, stop, thread: Some(thread) })
    }

    /// A handle the loop reads the steal from.
    pub fn clock(&self) -> StealClock {
        StealClock { steal_ns: Some(self.steal_ns.clone()) }
    }
}

impl Drop for StealSampler {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// The steal time the [`StealSampler`] last read (0 without one).
#[derive(Clone, Debug, Default)]
pub struct StealClock {
    steal_ns: Option<Arc<AtomicU64>>,
}

impl StealClock {
    /// The machine's cumulative steal time, ns (resolution 1/`USER_HZ`, up to
    /// [`STEAL_SAMPLE_INTERVAL_NS`] old).
    pub fn steal_ns(&self) -> u64 {
        self.steal_ns.as_ref().map_or(0, |s| s.load(Ordering::Relaxed))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_parsers_read_the_kernel_formats_and_refuse_others() {
        assert_eq!(schedstat_run_delay_ns(b"123456 7890 12\n"), Some(7890));
        assert_eq!(schedstat_run_delay_ns(b"123456\n"), None);
        let stat = b"cpu  95859 0 14554 60833 1001 0 379 5781 0 0\ncpu0 1 2 3 4 5 6 7 8 9 10\n";
        assert_eq!(proc_stat_steal_ticks(stat), Some(5781));
        assert_eq!(proc_stat_steal_ticks(b"cpu0 1 2 3 4 5 6 7 8\n"), None);
        assert_eq!(proc_stat_steal_ticks(b"cpu  1 2 x 4 5 6 7 8\n"), Some(8));
        assert_eq!(proc_stat_steal_ticks(b"cpu  1 2 3 4 5 6 7 8x\n"), None);
        assert_eq!(parse_u64(b"99999999999999999999999"), None);
    }

    #[test]
    fn the_counters_move_with_what_the_thread_does() {
        let reader = ThreadCounterReader::for_this_thread();
        let before = reader.read();
        // Burn 20 ms of CPU, then sleep 5 ms (a voluntary switch).
        let start = std::time::Instant::now();
        let mut x = 0u64;
        while start.elapsed() < std::time::Duration::from_millis(20) {
            x = std::hint::black_box(x.wrapping_add(1));
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
        let delta = reader.read().since(&before);
        // 20 ms running or waiting for the CPU (a loaded machine preempts the burn).
        assert!(delta.cpu_ns + delta.run_delay_ns >= 15_000_000, "{delta:?}");
        assert!(delta.voluntary_switches >= 1, "{delta:?}");
        assert!(reader.has_run_delay(), "Linux with CONFIG_SCHED_INFO");
        let sampler = StealSampler::spawn().expect("/proc/stat");
        let clock = sampler.clock();
        let first = clock.steal_ns();
        std::thread::sleep(std::time::Duration::from_millis(12));
        assert!(clock.steal_ns() >= first);
        drop(sampler);
        assert_eq!(StealClock::default().steal_ns(), 0);
    }
}
