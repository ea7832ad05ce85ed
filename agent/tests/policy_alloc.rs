//! Proves `Controller::act` performs no heap allocation: a counting global allocator (global only in this test
//! binary) counts allocations made by the current thread while counting is switched on.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use agent::policy::synth::{random_hierarchical, random_mlp};
use agent::policy::{Controller, Kernel};

struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn note() {
    // try_with: thread-local storage may be gone while a thread exits.
    let on = COUNTING.try_with(Cell::get).unwrap_or(false);
    if on {
        let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        System.alloc(layout)
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        System.alloc_zeroed(layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        System.realloc(ptr, layout, new_size)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        note();
        System.dealloc(ptr, layout)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations (and frees) the current thread makes while running `f`.
fn allocations_during(f: impl FnOnce()) -> u64 {
    ALLOCATIONS.with(|n| n.set(0));
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    ALLOCATIONS.with(Cell::get)
}

#[test]
fn the_counter_sees_allocations() {
    let n = allocations_during(|| {
        let v: Vec<f32> = std::hint::black_box(Vec::with_capacity(16));
        drop(v);
    });
    assert_eq!(n, 2, "one alloc and one free expected");
}

#[test]
fn act_allocates_nothing_for_single_and_hierarchical() {
    let single =
        Controller::single(random_mlp("actor", &[45, 512, 256, 128, 12], true, 1).expect("valid"));
    let hierarchical = random_hierarchical(45, &[512, 256, 128], 12, 2, 2).expect("valid");
    let obs: Vec<f32> = (0..45).map(|i| (i as f32 * 0.7).sin()).collect();
    let mut action = vec![0.0; 12];
    for mut controller in [single, hierarchical] {
        for kernel in Kernel::ALL {
            if !controller.set_kernel(kernel) {
                continue;
            }
            let mut scratch = controller.scratch();
            let n = allocations_during(|| {
                for step in 0..200 {
                    let mut o = [0.0_f32; 45];
                    o.copy_from_slice(&obs);
                    o[step % 45] += 0.5;
                    std::hint::black_box(controller.act(&o, &mut scratch, &mut action));
                }
            });
            assert_eq!(n, 0, "{:?} with {kernel:?} allocated", controller.kind());
        }
    }
}
