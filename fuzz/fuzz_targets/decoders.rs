//! libFuzzer's entry: the first byte picks the decoder's target (`targets()` of the harness), the
//! rest is the target's input; a broken check or an allocation in a decoder is a crash.
#![no_main]

#[path = "../../crates/parapose-core/tests/support/fuzz/mod.rs"]
#[allow(dead_code)] // the seeded driver (`run`, `Budget`, `Report`) is the bench's and the test's
mod fuzz;

use std::cell::RefCell;

use arbitrary::Unstructured;

thread_local! {
    /// The targets, made once: their recording buffers are reserved up front.
    static TARGETS: RefCell<Vec<Box<dyn fuzz::FuzzTarget>>> = RefCell::new(fuzz::targets());
}

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let Some((&selector, input)) = data.split_first() else { return };
    TARGETS.with_borrow_mut(|targets| {
        let index = usize::from(selector) % targets.len();
        let target = &mut targets[index];
        let mut tally = fuzz::Tally::default();
        if let Err(violation) = target.run_one(&mut Unstructured::new(input), &mut tally) {
            panic!("{}: {violation}", target.name());
        }
        assert_eq!(tally.allocations, 0, "{} allocated", target.name());
    });
});
