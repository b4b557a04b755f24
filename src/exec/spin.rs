//! Spinning helpers: the pool's other workers kept awake around a design (see the module
//! docs of [`super`] for the measurements). The state belongs to one [`Spin`] (one run's
//! executor), not to the process.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// Longest the helpers spin while a design's model is built ([`Design::wake`]).
const WAKE: Duration = Duration::from_micros(200);

/// Longest a helper lingers after a design for the next one ([`Design::linger`]).
const LINGER: Duration = Duration::from_millis(1);

/// The spinning state shared by the designs of one run.
#[derive(Debug, Default)]
pub struct Spin {
    /// Designs being evaluated now (all threads).
    active: AtomicUsize,
    /// Designs started so far: a lingering helper stops when it changes.
    started: Arc<AtomicUsize>,
}

/// One design under way: counted in [`Spin`] while alive.
pub(super) struct Design<'a> {
    spin: &'a Spin,
    alone: bool,
}

impl Spin {
    /// A design starts: counted as active until the guard drops; whether it is the only one
    /// decides whether helpers spin for it (when designs run in parallel the other workers
    /// are busy with those, and a spinner would only hold one of them up).
    pub(super) fn enter(&self) -> Design<'_> {
        let before = self.active.fetch_add(1, Ordering::Relaxed);
        self.started.fetch_add(1, Ordering::Release);
        Design {
            spin: self,
            alone: before == 0,
        }
    }
}

impl Drop for Design<'_> {
    fn drop(&mut self) {
        self.spin.active.fetch_sub(1, Ordering::Relaxed);
    }
}

/// Set when the design's model is built: the woken helpers stop spinning and return to the
/// pool, where the pose loop's helper jobs are about to arrive.
pub(super) struct Woken(Arc<AtomicBool>);

impl Woken {
    pub(super) fn ready(self) {
        self.0.store(true, Ordering::Release);
    }
}

impl Design<'_> {
    /// No other design is under way.
    pub(super) fn alone(&self) -> bool {
        self.alone
    }

    /// Wake the pool's other workers while this thread builds the design's model: each spins
    /// until [`Woken::ready`] (or [`WAKE`] passes). Waking a sleeping worker takes tens of us
    /// on this kind of VM; this way it overlaps the per-design setup instead of delaying the
    /// poses.
    pub(super) fn wake(&self) -> Woken {
        let ready = Arc::new(AtomicBool::new(false));
        let r = ready.clone();
        spin_other_workers(WAKE, move || r.load(Ordering::Acquire));
        Woken(ready)
    }

    /// Keep the pool's other workers spinning after the design until the next one starts (or
    /// [`LINGER`] passes): a worker that went to sleep costs the next design's caller about
    /// 12 us to wake (a system call and an interrupt to the idle vCPU) and slows its setup by
    /// about 7 us more.
    pub(super) fn linger(&self) {
        let started = self.spin.started.clone();
        let epoch = started.load(Ordering::Acquire);
        spin_other_workers(LINGER, move || started.load(Ordering::Acquire) != epoch);
    }
}

/// One job on every worker of the current pool but this one: each spins until `stop()` or
/// `limit` has passed, then goes back to the pool. The spawning thread may pop such a job
/// itself when it next waits inside rayon (a parallel batch of designs): there it returns at
/// once.
fn spin_other_workers(limit: Duration, stop: impl Fn() -> bool + Send + Clone + 'static) {
    let me = rayon::current_thread_index();
    for _ in 1..rayon::current_num_threads() {
        let stop = stop.clone();
        rayon::spawn(move || {
            if rayon::current_thread_index() == me {
                return;
            }
            let t = std::time::Instant::now();
            while !stop() && t.elapsed() < limit {
                // work the pool has queued meanwhile (the solver's parallel model fits
                // between two designs) is done here instead of waiting for this spinner
                if rayon::yield_now() != Some(rayon::Yield::Executed) {
                    std::hint::spin_loop();
                }
            }
        });
    }
}
