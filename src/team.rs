//! The one place that decides how a simulation's step shares its work between two cores: a
//! helper thread that stays awake for a whole run, so that splitting a stage costs about a
//! microsecond instead of a worker's wake-up.
//!
//! Why not rayon alone: a step of 10⁴ frictional spheres is about 170 µs, split into stages
//! (kick, pair forces, walls) with serial work between them. rayon's idle worker goes to sleep
//! within some 20 µs, and waking it costs about as much again on this 2-core virtual machine,
//! so a `rayon::join` per stage gained little or nothing (docs/performance.md). A helper that
//! spins through the run answers at once. It costs a core for the run's length, so
//! [`with_helper`] runs one only when asked (a parallel run).
//!
//! [`join`] runs its second closure on the helper when the calling thread is inside
//! [`with_helper`], and falls back to `rayon::join` elsewhere. Either way both closures run
//! to completion before it returns, and which closure computes what does not depend on the
//! route: results are the same bits with or without a helper.

use std::any::Any;
use std::cell::Cell;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicPtr, Ordering};
use std::sync::Mutex;

/// Spins of the helper between looks at its slot before it starts yielding its core (about
/// 50 µs): long enough to bridge the serial work between two stages of a step, short enough
/// to hand the core to rayon's workers during a list build.
const SPINS_BEFORE_YIELDING: u32 = 20_000;

/// A job posted to the helper: a type-erased closure that runs once.
struct Job {
    run: *mut (dyn FnMut() + Send),
    done: AtomicBool,
    panic: Mutex<Option<Box<dyn Any + Send>>>,
}

/// The helper's side: the slot it watches and the flag that ends it.
struct Helper {
    slot: AtomicPtr<Job>,
    stop: AtomicBool,
}

thread_local! {
    /// The helper of the run this thread is driving, if any.
    static CURRENT: Cell<*const Helper> = const { Cell::new(std::ptr::null()) };
}

/// Runs `body` with a helper thread beside it when `enabled` (otherwise just runs it): every
/// [`join`] that `body` makes on this thread runs its second closure on the helper.
pub fn with_helper<R>(enabled: bool, body: impl FnOnce() -> R) -> R {
    if !enabled || !CURRENT.get().is_null() {
        return body();
    }
    let helper = Helper {
        slot: AtomicPtr::new(std::ptr::null_mut()),
        stop: AtomicBool::new(false),
    };
    std::thread::scope(|s| {
        s.spawn(|| serve(&helper));
        CURRENT.set(&helper);
        // Whatever happens in `body`, the helper is told to stop before the scope joins it.
        struct Stop<'a>(&'a Helper);
        impl Drop for Stop<'_> {
            fn drop(&mut self) {
                CURRENT.set(std::ptr::null());
                self.0.stop.store(true, Ordering::Release);
            }
        }
        let _stop = Stop(&helper);
        body()
    })
}

/// The helper's loop: run each posted job, spin while idle, yield when idle for long.
fn serve(helper: &Helper) {
    let mut idle = 0u32;
    while !helper.stop.load(Ordering::Acquire) {
        let job = helper.slot.swap(std::ptr::null_mut(), Ordering::AcqRel);
        if job.is_null() {
            idle = idle.saturating_add(1);
            if idle < SPINS_BEFORE_YIELDING {
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
            continue;
        }
        idle = 0;
        // SAFETY: `join` keeps the job and its closure alive until `done` is set.
        let job = unsafe { &*job };
        let run = unsafe { &mut *job.run };
        if let Err(p) = catch_unwind(AssertUnwindSafe(run)) {
            *job.panic.lock().unwrap_or_else(|e| e.into_inner()) = Some(p);
        }
        job.done.store(true, Ordering::Release);
    }
}

/// `a()` on this thread and `b()` on the run's helper (or both through `rayon::join` outside
/// [`with_helper`]); returns when both are done. A panic in either is resumed here after both
/// have finished.
pub fn join<RA, RB>(a: impl FnOnce() -> RA + Send, b: impl FnOnce() -> RB + Send) -> (RA, RB)
where
    RA: Send,
    RB: Send,
{
    let helper = CURRENT.get();
    if helper.is_null() {
        return rayon::join(a, b);
    }
    // SAFETY: `with_helper` keeps the helper alive while CURRENT points at it.
    let helper = unsafe { &*helper };
    let mut b = Some(b);
    let mut out_b: Option<RB> = None;
    let mut call_b = || out_b = Some((b.take().expect("run once"))());
    let run: &mut (dyn FnMut() + Send) = &mut call_b;
    // SAFETY: the lifetime is erased only while this frame waits for `done` below, on every
    // path out of it (the guard waits during an unwind too), so the closure outlives its use.
    let run: *mut (dyn FnMut() + Send + 'static) = unsafe { std::mem::transmute(run) };
    let job = Job {
        run,
        done: AtomicBool::new(false),
        panic: Mutex::new(None),
    };
    struct Wait<'a>(&'a Job);
    impl Drop for Wait<'_> {
        fn drop(&mut self) {
            while !self.0.done.load(Ordering::Acquire) {
                std::hint::spin_loop();
            }
        }
    }
    helper
        .slot
        .store(&job as *const Job as *mut Job, Ordering::Release);
    let wait = Wait(&job);
    let out_a = a();
    drop(wait);
    let panicked = job.panic.lock().unwrap_or_else(|e| e.into_inner()).take();
    if let Some(p) = panicked {
        resume_unwind(p);
    }
    (out_a, out_b.expect("the helper ran it"))
}

/// Whether this thread is inside [`with_helper`], so that a [`join`] costs about a
/// microsecond rather than a worker's wake-up.
pub fn helper_is_awake() -> bool {
    !CURRENT.get().is_null()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_join_on_the_helper_gives_what_a_join_without_one_gives() {
        let work = |k: u64| (0..10_000u64).map(|i| (i * k) % 7).sum::<u64>();
        let plain = join(|| work(3), || work(5));
        let helped = with_helper(true, || {
            assert!(helper_is_awake());
            (0..100)
                .map(|_| join(|| work(3), || work(5)))
                .last()
                .unwrap()
        });
        assert_eq!(plain, helped);
        assert!(!helper_is_awake());
    }

    #[test]
    fn a_panic_on_the_helper_reaches_the_caller_after_both_halves() {
        let r = std::panic::catch_unwind(|| {
            with_helper(true, || join(|| 1, || -> i32 { panic!("on the helper") }))
        });
        assert!(r.is_err());
        // The helper was stopped with the run: a new one starts.
        assert_eq!(with_helper(true, || join(|| 2, || 3)), (2, 3));
    }
}
