//! `SerialTracker` through a real pty (`openpty`): frames written to the master are read by
//! `serialport` on the slave's path, decoded and published; garbage, truncated and NaN frames
//! are counted by the decoder; a missing or busy device is a clear error naming it; closing the
//! master is seen as a disconnection.

use std::fs::File;
use std::io::Write;
use std::os::fd::{FromRawFd, OwnedFd};
use std::time::{Duration, Instant};

use parapose_core::protocol::{CtrackEncoder, CtrackFormat, PoseBounds, CTRACK_FRAME_LEN};
use parapose_rt::drivers::serial_tracker::{SerialTracker, SerialTrackerError};

#[path = "support/tracker_wait.rs"]
mod tracker_wait;
use tracker_wait::wait_for_sample;

/// A pty: the master as a file to write to, and the slave's device path.
fn pty() -> (File, OwnedFd, String) {
    let (mut master, mut slave) = (0, 0);
    // SAFETY: two valid out-pointers; null name, termios and winsize are allowed.
    let rc = unsafe {
        libc::openpty(&mut master, &mut slave, std::ptr::null_mut(), std::ptr::null(), std::ptr::null())
    };
    assert_eq!(rc, 0, "openpty: {}", std::io::Error::last_os_error());
    // SAFETY: openpty returned two fresh descriptors that nothing else owns.
    let (master, slave) = unsafe { (File::from(OwnedFd::from_raw_fd(master)), OwnedFd::from_raw_fd(slave)) };
    let path = std::fs::read_link(format!("/proc/self/fd/{}", std::os::fd::AsRawFd::as_raw_fd(&slave)))
        .unwrap()
        .to_string_lossy()
        .into_owned();
    (master, slave, path)
}

fn frame(pose: &[f64; 6]) -> [u8; CTRACK_FRAME_LEN] {
    let mut out = [0u8; CTRACK_FRAME_LEN];
    CtrackEncoder::default().encode(pose, &mut out).unwrap();
    out
}

fn pose(k: u32) -> [f64; 6] {
    let v = f64::from(k) * 1e-4;
    [v, -v, 0.1985, 0.0175, -0.0175, v]
}

fn close_to(a: &[f64; 6], b: &[f64; 6]) -> bool {
    // The wire keeps 4 decimals of mm and 7 of rad.
    a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-7)
}

#[test]
fn frames_through_a_pty_are_published_and_garbage_is_counted() {
    let (mut master, _slave, path) = pty();
    let tracker = SerialTracker::open(&path, 115_200, CtrackFormat::default(), PoseBounds::DEFAULT).unwrap();
    assert_eq!(tracker.device(), path);
    let mut source = tracker.source();
    for k in 1..=5 {
        master.write_all(&frame(&pose(k))).unwrap();
        let sample = wait_for_sample(&mut source, u64::from(k));
        assert!(close_to(&sample.pose, &pose(k)), "{:?} vs {:?}", sample.pose, pose(k));
        assert_eq!(sample.capture_ns, None, "the ASCII frame has no capture time");
    }
    // Garbage, a truncated frame, a frame with a NaN field, then a good one.
    master.write_all(b"\x00\xffnoise\n").unwrap();
    master.write_all(&frame(&pose(6))[..40]).unwrap();
    let mut nan = frame(&pose(7));
    nan[11..21].copy_from_slice(b"       nan");
    master.write_all(&nan).unwrap();
    master.write_all(&frame(&pose(8))).unwrap();
    let sample = wait_for_sample(&mut source, 6);
    assert!(close_to(&sample.pose, &pose(8)));
    let stats = tracker.stop();
    assert_eq!((stats.published, stats.decoder.frames), (6, 6));
    assert_eq!(stats.bytes, 6 * 77 + 8 + 40 + 77);
    assert!(stats.decoder.rejected_frames >= 1, "{stats:?}");
    assert!(stats.decoder.dropped_bytes >= 8 + 40, "{stats:?}");
    assert!(!stats.disconnected);
}

#[test]
fn closing_the_other_end_is_a_disconnection() {
    let (master, slave, path) = pty();
    let tracker = SerialTracker::open(&path, 115_200, CtrackFormat::default(), PoseBounds::DEFAULT).unwrap();
    drop(slave);
    drop(master);
    let start = Instant::now();
    while !tracker.stats().disconnected {
        assert!(start.elapsed() < Duration::from_secs(2), "the reader never saw the pty close");
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_missing_device_is_a_clear_error_naming_it() {
    let error = SerialTracker::open("/dev/ttyNOSUCH9", 115_200, CtrackFormat::default(), PoseBounds::DEFAULT)
        .unwrap_err();
    assert!(matches!(error, SerialTrackerError::Open { .. }), "{error:?}");
    assert!(error.to_string().contains("/dev/ttyNOSUCH9"), "{error}");
}

#[test]
fn a_busy_device_is_a_clear_error_naming_it() {
    let (_master, _slave, path) = pty();
    let _first = SerialTracker::open(&path, 115_200, CtrackFormat::default(), PoseBounds::DEFAULT).unwrap();
    let error =
        SerialTracker::open(&path, 115_200, CtrackFormat::default(), PoseBounds::DEFAULT).unwrap_err();
    assert!(error.to_string().contains(&path), "{error}");
}

#[test]
fn too_low_a_baud_rate_is_refused() {
    let error =
        SerialTracker::open("/dev/null", 9600, CtrackFormat::default(), PoseBounds::DEFAULT).unwrap_err();
    assert!(matches!(error, SerialTrackerError::Baud { baud: 9600 }), "{error:?}");
}
