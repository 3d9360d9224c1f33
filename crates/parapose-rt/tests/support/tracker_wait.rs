//! Waiting for a tracker driver's reader thread to publish, for the driver tests.

use std::time::{Duration, Instant};

use parapose_rt::{TrackerSample, TrackerSource};

/// Waits up to 2 s for the source's sample `sequence` (or a later one).
pub fn wait_for_sample(source: &mut impl TrackerSource, sequence: u64) -> TrackerSample {
    let start = Instant::now();
    loop {
        if let Some(sample) = source.latest().filter(|s| s.sequence >= sequence) {
            return sample;
        }
        assert!(start.elapsed() < Duration::from_secs(2), "sample {sequence} never published");
        std::thread::sleep(Duration::from_millis(1));
    }
}
