//! Single-sample inference allocates nothing: a counting global allocator around the system
//! one counts the allocations made by the current thread (the test harness's own threads
//! allocate concurrently, so a global count would not be about `predict`).
//!
//! The `unsafe` here is the `GlobalAlloc` contract of a test-only instrument that forwards to
//! `System`; the library itself is `#![forbid(unsafe_code)]`.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use learn::{FeatureSet, Preset, TrainConfig, Trained};

struct Counting;

thread_local! {
    // Const-initialized: reading it never allocates, so it is safe inside the allocator.
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn count() -> usize {
    ALLOCS.with(|c| c.get())
}

fn bump() {
    ALLOCS.with(|c| c.set(c.get() + 1));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump();
        // SAFETY: forwards the caller's valid layout to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was allocated by `System` with this layout (see `alloc`).
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump();
        // SAFETY: as above; `System` owns `ptr`.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn single_sample_inference_does_not_allocate() {
    for (preset, set) in [
        (Preset::PaperResults, FeatureSet::Phase),
        (Preset::PaperMethod, FeatureSet::Paper),
    ] {
        let mut model = Trained::untrained(TrainConfig::new(preset, set), 3).expect("model");
        let x: Vec<f64> = (0..set.len()).map(|i| 0.1 * i as f64).collect();
        let mut out = [0.0; 3];
        let mut sum = 0.0;
        let before = count();
        for i in 0..1000 {
            model.predict(&x, &mut out);
            sum += out[i % 3];
        }
        let after = count();
        assert!(sum.is_finite());
        assert_eq!(
            after - before,
            0,
            "{set}: predict allocated {} times",
            after - before
        );
        // The counter works: an allocation in the same window is seen.
        let before = count();
        let v = std::hint::black_box(vec![0u8; 64]);
        assert!(count() > before && v.len() == 64);
    }
}
