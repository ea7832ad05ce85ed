//! Proves the control thread allocates nothing per tick after warm-up, in recover with a policy (and across
//! commands, snapshots and a policy swap): a counting global allocator (global only in this test binary) counts what
//! threads marked by the runtime's start hook allocate or free.
//!
//! The physics step itself allocates, in both profiles: with debug assertions (dev and test profiles) about 9
//! allocations and frees per tick, most of them rapier's debug-only checks of its contact graph; in a release build
//! (`cargo test --release -p agent --no-default-features --test runtime_alloc`) about 0.8 per tick
//! (`physics_step_allocates` below prints it). The sim benchmark's settled standing and lying loops make none per
//! step (`vendor/rapier3d/PATCHES.md`), so what allocates here is a step the bench does not take. So with the sim
//! backend the physics step is excluded: a wrapper unmarks the thread around `tick_pd`. Everything else the thread
//! does — the runtime, reading and writing the simulated robot — is counted. With the fake hardware backend nothing
//! is excluded.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};

use agent::robot::{Backend, BackendError, RobotInfo};
use agent::runtime::{Command, Mode, Runtime, RuntimeConfig, RuntimeHandle};
use common::*;
use sim::{Disturbance, RobotState, NUM_JOINTS};

struct Counting;

thread_local! {
    static MARKED: Cell<bool> = const { Cell::new(false) };
}
static RT_ALLOCATIONS: AtomicU64 = AtomicU64::new(0);
/// The count is global over every marked thread: tests in this binary run one at a time.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner())
}

fn note() {
    // try_with: thread-local storage may be gone while a thread exits.
    if MARKED.try_with(Cell::get).unwrap_or(false) {
        RT_ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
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

/// The sim backend with its physics step left out of the count.
struct PhysicsUncounted(Box<dyn Backend>);

impl Backend for PhysicsUncounted {
    fn info(&self) -> &RobotInfo {
        self.0.info()
    }
    fn read(&mut self, out: &mut RobotState) {
        self.0.read(out)
    }
    fn write(&mut self, q_des: &[f32; NUM_JOINTS]) {
        self.0.write(q_des)
    }
    fn pd_rate_hz(&self) -> f64 {
        self.0.pd_rate_hz()
    }
    fn tick_pd(&mut self) -> Result<(), BackendError> {
        MARKED.with(|m| m.set(false));
        let r = self.0.tick_pd();
        MARKED.with(|m| m.set(true));
        r
    }
    fn is_paced(&self) -> bool {
        self.0.is_paced()
    }
    fn disturb(&mut self, d: &Disturbance) -> Result<(), BackendError> {
        self.0.disturb(d)
    }
    fn is_simulated(&self) -> bool {
        self.0.is_simulated()
    }
}

fn mark_control_thread() {
    MARKED.with(|m| m.set(true));
}

/// Allocations by the control thread while it runs `ticks` more ticks.
fn allocations_over(h: &RuntimeHandle, ticks: u64, during: impl Fn()) -> (u64, u64) {
    let start = h.snapshot().tick;
    let before = RT_ALLOCATIONS.load(Ordering::SeqCst);
    during();
    let end = wait_for(h, "ticks", |s| s.tick >= start + ticks).tick;
    (RT_ALLOCATIONS.load(Ordering::SeqCst) - before, end - start)
}

#[test]
fn the_counter_sees_the_control_thread() {
    let _serial = serial();
    let (rt, h) = Runtime::spawn_with_hook(
        sim_backend(),
        None,
        RuntimeConfig::default(),
        mark_control_thread,
    )
    .unwrap();
    wait_for(&h, "start", |s| s.tick > 0);
    let before = RT_ALLOCATIONS.load(Ordering::SeqCst);
    // Flip rebuilds the rapier world: a known allocation on the control thread (sim-only disturbance).
    h.command(Command::Disturb(sim::Disturbance::Flip { height: 0.3 }), T)
        .unwrap();
    assert!(RT_ALLOCATIONS.load(Ordering::SeqCst) > before);
    rt.shutdown().unwrap();
}

#[test]
fn no_allocation_per_tick_in_recover_with_a_policy() {
    let _serial = serial();
    let backends: [(&str, Box<dyn Backend>); 2] = [
        ("sim", Box::new(PhysicsUncounted(sim_backend()))),
        ("fake hardware", Box::new(FakeHardware::new())),
    ];
    for (name, robot) in backends {
        let (rt, h) = Runtime::spawn_with_hook(
            robot,
            Some(("a".into(), tame_policy(1))),
            RuntimeConfig::default(),
            mark_control_thread,
        )
        .unwrap();
        assert_eq!(h.command(Command::Recover, T).unwrap().mode, Mode::Recover);
        wait_for(&h, "warm-up", |s| s.tick > 400);
        let (n, ticks) = allocations_over(&h, 2000, || {
            // Commands, snapshots, events and a policy swap while counting: none of them allocates on the thread.
            for _ in 0..5 {
                assert!(h.command(Command::Recover, T).is_ok());
                let _ = h.snapshot();
            }
            h.stage_policy("b".into(), tame_policy(2), T).unwrap();
            let mut ev = Vec::new();
            h.drain_events(&mut ev);
        });
        assert_eq!(h.snapshot().mode, Mode::Recover, "{name}");
        assert_eq!(n, 0, "{name}: {n} allocations over {ticks} ticks");
        rt.shutdown().unwrap();
    }
}

/// The exclusion above: the physics step allocates in both profiles. It fails (and the wrapper can go) once it stops.
#[test]
fn physics_step_allocates() {
    let _serial = serial();
    let (rt, h) = Runtime::spawn_with_hook(
        sim_backend(),
        None,
        RuntimeConfig::default(),
        mark_control_thread,
    )
    .unwrap();
    wait_for(&h, "warm-up", |s| s.tick > 400);
    let (n, ticks) = allocations_over(&h, 400, || {});
    println!(
        "rapier step: {:.1} allocations + frees per tick",
        n as f64 / ticks as f64
    );
    assert!(
        n > 0,
        "the physics step no longer allocates: drop the exclusion"
    );
    rt.shutdown().unwrap();
}
