//! The fuzz harness (ours): a case runs on its own thread under three
//! rules: no panic, an answer within a time limit, and no more live memory
//! than 16× the input plus 64 MB. A counting allocator, installed for this
//! test binary only, tracks each thread's live bytes and their peak.
//! Memory a case's work allocates on other threads (rayon's) is not counted.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::panic::AssertUnwindSafe;
use std::sync::mpsc;
use std::time::Duration;

struct Counting;

thread_local! {
    static LIVE: Cell<usize> = const { Cell::new(0) };
    static PEAK: Cell<usize> = const { Cell::new(0) };
}

fn grew(by: usize) {
    let _ = LIVE.try_with(|live| {
        let now = live.get() + by;
        live.set(now);
        let _ = PEAK.try_with(|peak| peak.set(peak.get().max(now)));
    });
}

fn shrank(by: usize) {
    let _ = LIVE.try_with(|live| live.set(live.get().saturating_sub(by)));
}

// SAFETY: every call is forwarded to the system allocator unchanged; the
// counters are const-initialised thread-locals, which never allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            grew(layout.size());
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        shrank(layout.size());
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            grew(layout.size());
        }
        p
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            shrank(layout.size());
            grew(new_size);
        }
        p
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// How long a case may take before it counts as a hang.
pub const CASE_TIME: Duration = Duration::from_secs(10);

/// The most live memory a case on `input_len` bytes may hold.
pub fn memory_budget(input_len: usize) -> usize {
    16 * input_len + (64 << 20)
}

/// Runs `case` under the rules; `Err` says which it broke.
pub fn run_case(input_len: usize, time: Duration, case: impl FnOnce() + Send + 'static) -> Result<(), String> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        LIVE.with(|l| l.set(0));
        PEAK.with(|p| p.set(0));
        let ok = std::panic::catch_unwind(AssertUnwindSafe(case)).is_ok();
        let _ = tx.send((ok, PEAK.with(|p| p.get())));
    });
    let budget = memory_budget(input_len);
    match rx.recv_timeout(time) {
        Ok((false, _)) => Err("panicked".into()),
        Ok((true, peak)) if peak > budget => Err(format!("held {peak} bytes at its peak, over the {budget} allowed")),
        Ok((true, _)) => Ok(()),
        Err(_) => Err(format!("no answer in {time:?}: a hang")),
    }
}

/// The harness catches what it is for: a planted panic, a planted
/// allocation over the budget and a planted hang each fail their case, and
/// an honest case passes.
#[test]
fn the_harness_catches_a_planted_panic_allocation_and_hang() {
    let quick = Duration::from_millis(300);
    assert_eq!(run_case(100, quick, || {}), Ok(()));
    let err = run_case(100, quick, || panic!("planted")).unwrap_err();
    assert!(err.contains("panicked"), "{err}");
    let err = run_case(100, quick, || {
        let v = vec![1u8; memory_budget(100) + 1];
        std::hint::black_box(&v);
    })
    .unwrap_err();
    assert!(err.contains("over the"), "{err}");
    // Within the budget, freed memory does not add up.
    assert_eq!(
        run_case(100, quick, || {
            for _ in 0..8 {
                std::hint::black_box(vec![1u8; 32 << 20]);
            }
        }),
        Ok(())
    );
    let err = run_case(100, quick, || std::thread::sleep(Duration::from_secs(2))).unwrap_err();
    assert!(err.contains("hang"), "{err}");
}
