//! A counting global allocator for the no-allocation tests. Each test binary that includes
//! this file declares `#[global_allocator] static ALLOC: counting::Counting = counting::Counting;`
//! (a global allocator can exist once per binary).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    /// Allocations made by this thread while counting is on.
    static COUNT: Cell<Option<u64>> = const { Cell::new(None) };
}

/// Counts the allocations of the current thread while [`allocations`] runs.
pub struct Counting;

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = COUNT.try_with(|c| {
            if let Some(n) = c.get() {
                c.set(Some(n + 1));
            }
        });
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = COUNT.try_with(|c| {
            if let Some(n) = c.get() {
                c.set(Some(n + 1));
            }
        });
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Runs `f` and returns how many allocations this thread made meanwhile.
pub fn allocations(f: impl FnOnce()) -> u64 {
    COUNT.with(|c| c.set(Some(0)));
    f();
    COUNT.with(|c| c.replace(None)).unwrap_or(0)
}

/// Runs `ticks` simulator ticks of `cfg` with the recorder and the metrics attached and
/// returns the allocations they made, whether the run ended early, and the ticks folded.
pub fn tick_allocations(cfg: &ppc_sim::Config, ticks: usize) -> (u64, bool, u64) {
    use ppc_sim::{MetricsProbe, Probe, Recorder, Simulator};
    let mut sim = Simulator::new(cfg).unwrap();
    let mut rec = Recorder::new(cfg.dof(), cfg.record_every, cfg.steps);
    let mut metrics = MetricsProbe::new(cfg.dof());
    let mut ended = false;
    let n = allocations(|| {
        for _ in 0..ticks {
            let end = sim.tick();
            let v = sim.view();
            rec.observe(&v);
            metrics.observe(&v);
            if end.is_some() {
                ended = true;
                break;
            }
        }
    });
    (n, ended, metrics.count())
}
