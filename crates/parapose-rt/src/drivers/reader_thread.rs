//! [`ReaderThread`]: the thread a tracker driver reads its device on, with a clean stop: the
//! driver's loop checks the stop flag at least once per read timeout ([`STOP_POLL`], also the
//! step of [`sleep_unless_stopped`] between reconnections); [`ReaderThread::stop`] (or dropping
//! it) sets the flag and joins.

use std::os::unix::thread::JoinHandleExt;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use crate::time::schedule::{set_thread_fifo, Grant};

/// How often a reader checks its stop flag while nothing arrives (its read timeout).
pub const STOP_POLL: Duration = Duration::from_millis(20);

/// Sleep `duration` in [`STOP_POLL`] steps (a reconnection's backoff); `false` when asked to
/// stop meanwhile.
pub fn sleep_unless_stopped(duration: Duration, stop: &AtomicBool) -> bool {
    let mut left = duration;
    while !left.is_zero() {
        if stop.load(Ordering::Relaxed) {
            return false;
        }
        let step = left.min(STOP_POLL);
        std::thread::sleep(step);
        left -= step;
    }
    !stop.load(Ordering::Relaxed)
}

/// A named thread running a reader loop until asked to stop.
#[derive(Debug)]
pub struct ReaderThread {
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<()>>,
}

impl ReaderThread {
    /// Run `body(stop)` on a thread named `name`; `body` returns once `stop` is set (or its
    /// device is gone).
    pub fn spawn(
        name: &str,
        body: impl FnOnce(&AtomicBool) + Send + 'static,
    ) -> std::io::Result<ReaderThread> {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let handle = std::thread::Builder::new().name(name.into()).spawn(move || body(&flag))?;
        Ok(ReaderThread { stop, handle: Some(handle) })
    }

    /// Put the reader under `SCHED_FIFO` at `priority` (1…99). A driver's reader should outrank
    /// the loop it feeds: it holds the CPU for microseconds per read, while a loop that spins to
    /// its deadlines (or computes) on the reader's CPU would otherwise hold each sample back until
    /// it sleeps, i.e. until after the tick that should have used it.
    pub fn set_fifo_priority(&self, priority: i32) -> Grant {
        match &self.handle {
            // SAFETY: the handle is not joined, so its thread (or at least its pthread_t, until
            // joined) is live.
            Some(handle) if !handle.is_finished() => unsafe {
                set_thread_fifo(handle.as_pthread_t(), priority)
            },
            _ => Grant::Refused { errno: libc::ESRCH },
        }
    }

    /// Whether the loop has ended (stopped, or its device gone).
    pub fn is_finished(&self) -> bool {
        self.handle.as_ref().is_none_or(|h| h.is_finished())
    }

    /// Ask the loop to stop and wait for it (at most about one read timeout).
    pub fn stop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(handle) = self.handle.take() {
            // A panic in the reader has already been reported on stderr; the slot just goes stale.
            let _ = handle.join();
        }
    }
}

impl Drop for ReaderThread {
    fn drop(&mut self) {
        self.stop();
    }
}
