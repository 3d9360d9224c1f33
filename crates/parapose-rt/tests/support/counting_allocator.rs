//! A global allocator that counts the allocations of the process's threads but its main one (all of
//! them: the runtime's loop runs on its own thread), for the tests that check a path allocates
//! nothing. Include it with `#[path = "support/counting_allocator.rs"] mod counting_allocator;` in a
//! test binary of its own (it installs itself as that binary's global allocator); read the count with
//! [`allocations`].
//!
//! The main thread is libtest's harness, which runs every test on a thread of its own and meanwhile
//! waits for its result: its first blocking wait allocates (the channel's waiter context and its
//! entry in the waker list). Unloaded, that happens before the test reads its first count; on a
//! loaded machine the harness thread can be scheduled only after it, inside the measured window
//! (seen as "4 allocations" once at load 10; 2 in 11 of 12 runs of `udp_no_alloc` sharing one
//! CPU) — so it is not counted.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

struct Counting;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

/// 1 for an allocation on a thread of the test, 0 on the harness's.
fn counted() -> u64 {
    // SAFETY: `gettid` and `getpid` cannot fail and touch no memory; the main thread's id is the
    // process's.
    u64::from(unsafe { libc::gettid() != libc::getpid() })
}

// SAFETY: forwards to the system allocator; counting is two system calls and one relaxed atomic add.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(counted(), Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(counted(), Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations (and reallocations) so far, every thread but the harness's.
pub fn allocations() -> u64 {
    ALLOCATIONS.load(Ordering::SeqCst)
}
