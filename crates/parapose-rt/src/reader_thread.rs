//! [`ReaderThread`]: the thread a tracker driver reads its device on, with a clean stop: the
//! driver's loop checks the stop flag at least once per read timeout; [`ReaderThread::stop`]
//! (or dropping it) sets the flag and joins.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;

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
