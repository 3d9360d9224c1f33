//! The tick's side of the live view allocates nothing: `ViewTap::offer` (the one call the tick
//! makes for the view, in `TelemetrySender::send`), with room in the ring and with the ring full,
//! while the view's thread drains it. Counted on this thread only (the view's thread and the
//! server allocate, off the loop).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};

use parapose_core::presets::thesis_spec;
use parapose_core::RobotModel;
use parapose_rt::telemetry::records::{EventKind, EventRecord};
use parapose_rt::{TelemetryItem, ViewOptions, ViewServer};

struct CountingHere;

static HERE: AtomicU64 = AtomicU64::new(0);
thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

fn count() {
    if COUNTING.with(Cell::get) {
        HERE.fetch_add(1, Ordering::Relaxed);
    }
}

// SAFETY: forwards to the system allocator; counting is a thread-local read and a relaxed add.
unsafe impl GlobalAlloc for CountingHere {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingHere = CountingHere;

#[test]
fn offering_to_the_view_allocates_nothing() {
    let model = RobotModel::new(&thesis_spec()).unwrap();
    let server =
        ViewServer::start(model, ViewOptions { port: 0, ring_capacity: 64, ..ViewOptions::default() })
            .unwrap();
    let mut tap = server.live_tap();
    let item = TelemetryItem::Event(EventRecord {
        kind: EventKind::MissedReply,
        tick: 0,
        time_s: 0.0,
        monotonic_ns: 0,
        index: None,
        value: 1.0,
    });
    COUNTING.with(|c| c.set(true));
    // Far more than the ring holds: some pushes find it full (dropped, counted), most find room.
    for _ in 0..200_000 {
        tap.offer(item);
    }
    COUNTING.with(|c| c.set(false));
    assert_eq!(HERE.load(Ordering::Relaxed), 0, "ViewTap::offer allocated");
    drop(tap);
    let stats = server.finish();
    assert_eq!(stats.ticks, 0);
}
