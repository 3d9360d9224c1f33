//! A tracker driver's reader thread raised to SCHED_FIFO (as the Python binding raises it one above
//! the loop): refused with EINVAL for an invalid priority; granted (as root) it is what the kernel
//! reports for the thread, read from /proc. Its own test binary: no other test's reader thread of
//! the same name runs in this process.

use parapose_core::protocol::PoseBounds;
use parapose_rt::drivers::udp_tracker::UdpTracker;
use parapose_rt::Grant;

/// `(policy, rt_priority)` of this process's thread named `comm` (/proc: fields 41 and 40); a
/// thread that ends while the directory is read is skipped.
fn thread_policy(comm: &str) -> Option<(u32, u32)> {
    for task in std::fs::read_dir("/proc/self/task").ok()?.flatten() {
        let Ok(stat) = std::fs::read_to_string(task.path().join("stat")) else { continue };
        let Some((name, rest)) = stat.split_once(" (").and_then(|(_, s)| s.rsplit_once(") ")) else {
            continue;
        };
        if name == comm {
            // `rest` starts at field 3 (state): field n is rest's (n - 3)th.
            let fields: Vec<&str> = rest.split_whitespace().collect();
            return Some((fields[41 - 3].parse().ok()?, fields[40 - 3].parse().ok()?));
        }
    }
    None
}

/// [`thread_policy`] once the thread has named itself (a new thread sets its own name when it
/// starts, which may be after `spawn` returned), waiting up to 2 s.
fn named_thread_policy(comm: &str) -> Option<(u32, u32)> {
    let start = std::time::Instant::now();
    loop {
        let policy = thread_policy(comm);
        if policy.is_some() || start.elapsed() > std::time::Duration::from_secs(2) {
            return policy;
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
}

#[test]
fn the_reader_can_be_raised_to_sched_fifo() {
    let tracker = UdpTracker::spawn("127.0.0.1:0", PoseBounds::DEFAULT).unwrap();
    // The kernel cuts thread names to 15 bytes.
    assert_eq!(named_thread_policy("parapose-udp-tr"), Some((0, 0)), "SCHED_OTHER before");
    // An invalid priority is refused by every kernel, whatever the privileges.
    assert_eq!(tracker.set_reader_fifo_priority(1000), Grant::Refused { errno: libc::EINVAL });
    match tracker.set_reader_fifo_priority(81) {
        Grant::Granted => assert_eq!(thread_policy("parapose-udp-tr"), Some((1, 81))),
        Grant::Refused { errno } => assert_eq!(errno, libc::EPERM),
        other => panic!("{other:?}"),
    }
    tracker.stop();
}
