//! The fork–join pool every parallel loop runs on: `threads − 1` workers beside the calling
//! thread, which share a loop's pieces through one atomic counter. A worker that finds no work
//! spins briefly before it sleeps, so starting a loop costs one to three microseconds where bevy's
//! task pool took 7–70 µs on the same machine (`cargo bench --bench pool`; benches/README.md,
//! twelfth session). Which thread runs which piece never changes a result: the loops make sure of
//! that (tested by the 1-vs-2-thread byte test).

use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};

/// How many times an idle worker looks for work before it sleeps: about 9 µs at the 34 ns per
/// `spin_loop` of `benches/README.md`'s twelfth session. A spinning worker slows the thread
/// beside it (fourteenth session, 10^3 agents on two threads: the serial Broadcast stage took
/// 94–167 ns per follower-step while the worker spun 2^14 times, 76–100 with 2^8), and the
/// caller never waits for a sleeping worker to start (it claims the pieces itself), so a short
/// spin costs little: 2.9 µs per loop after a 100 µs gap against 2.0 with 2^14.
const SPINS_BEFORE_SLEEP: u32 = 1 << 8;

/// The most pieces one loop is cut into (the claim word's 16 bits).
pub const MAX_PIECES: usize = u16::MAX as usize;

/// A loop's job with its lifetime erased: it lives on the stack of [`Pool::run`], which does not
/// return before every piece has ended.
type Job = *const (dyn Fn(usize) + Sync);

/// What the calling thread and the workers share.
struct Shared {
    /// `epoch << 32 | pieces << 16 | next`: which loop runs, how many pieces it has, and the
    /// next piece to claim. A piece is claimed by moving `next` on with a compare-and-swap, so
    /// a worker late for one loop can never claim a piece of the next.
    claim: AtomicU64,
    /// Pieces of the current loop that have ended.
    ended: AtomicUsize,
    /// The current loop's job: written by the caller before the claim word names the loop, read
    /// by a thread only after it has claimed one of the loop's pieces.
    job: std::cell::UnsafeCell<Option<Job>>,
    /// The first panic of a piece, given back to the caller.
    panic: Mutex<Option<Box<dyn std::any::Any + Send>>>,
    /// Workers asleep, and where they sleep.
    sleeping: AtomicUsize,
    bed: Mutex<()>,
    alarm: Condvar,
}

// SAFETY: `job` is written only by the caller holding `Pool::caller`, while no thread can read
// it (between loops, or before the claim word names the loop); it is read only after a
// successful claim of a piece of the loop it belongs to, which cannot end before that piece
// does. The job itself is `Sync`.
unsafe impl Sync for Shared {}
unsafe impl Send for Shared {}

fn unpack(claim: u64) -> (u32, usize, usize) {
    ((claim >> 32) as u32, ((claim >> 16) & 0xFFFF) as usize, (claim & 0xFFFF) as usize)
}

impl Shared {
    /// Claims and runs pieces of loop `epoch` until none is left (at once if the loop running is
    /// already another).
    fn work_on(&self, epoch: u32) {
        loop {
            let claim = self.claim.load(Ordering::Acquire);
            let (now, pieces, next) = unpack(claim);
            if now != epoch || next >= pieces {
                return;
            }
            if self.claim.compare_exchange_weak(claim, claim + 1, Ordering::AcqRel, Ordering::Acquire).is_err() {
                continue;
            }
            // SAFETY: piece `next` of this loop is ours and has not ended, so the loop's job
            // is in place and stays so until we say the piece ended.
            let job = unsafe { (*self.job.get()).expect("a job while a loop runs") };
            // SAFETY: as above, the job outlives the piece.
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| unsafe { (*job)(next) }));
            if let Err(payload) = result {
                self.panic.lock().unwrap_or_else(std::sync::PoisonError::into_inner).get_or_insert(payload);
            }
            self.ended.fetch_add(1, Ordering::AcqRel);
        }
    }

    /// A worker's life: wait for a loop (spinning, then asleep), help with it, again.
    fn serve(&self) {
        let mut seen = unpack(self.claim.load(Ordering::Acquire)).0;
        loop {
            let mut spins = 0u32;
            let epoch = loop {
                let epoch = unpack(self.claim.load(Ordering::SeqCst)).0;
                if epoch != seen {
                    break epoch;
                }
                spins += 1;
                if spins < SPINS_BEFORE_SLEEP {
                    std::hint::spin_loop();
                    continue;
                }
                let mut bed = self.bed.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
                self.sleeping.fetch_add(1, Ordering::SeqCst);
                while unpack(self.claim.load(Ordering::SeqCst)).0 == seen {
                    bed = self.alarm.wait(bed).unwrap_or_else(std::sync::PoisonError::into_inner);
                }
                self.sleeping.fetch_sub(1, Ordering::SeqCst);
                spins = 0;
            };
            seen = epoch;
            self.work_on(epoch);
        }
    }
}

/// A fork–join pool: [`Pool::run`] runs a loop's pieces on the calling thread and the workers.
pub struct Pool {
    shared: Arc<Shared>,
    workers: usize,
    /// Held by the thread whose loop is running; another caller meanwhile (a second simulation
    /// of a sweep, a loop inside a loop) runs its loop by itself.
    caller: Mutex<u32>,
}

impl Pool {
    /// A pool of `threads` threads in all: the caller and `threads − 1` workers, which live as
    /// long as the process (fewer if the system refuses to start some).
    pub fn new(threads: usize) -> Self {
        let shared = Arc::new(Shared {
            claim: AtomicU64::new(0),
            ended: AtomicUsize::new(0),
            job: std::cell::UnsafeCell::new(None),
            panic: Mutex::new(None),
            sleeping: AtomicUsize::new(0),
            bed: Mutex::new(()),
            alarm: Condvar::new(),
        });
        // A worker the system refuses to start is one fewer: the loops run on those there are.
        let workers = (1..threads.max(1))
            .take_while(|k| {
                let shared = Arc::clone(&shared);
                std::thread::Builder::new().name(format!("ecoswarm-{k}")).spawn(move || shared.serve()).is_ok()
            })
            .count();
        Self { shared, workers, caller: Mutex::new(0) }
    }

    /// Threads that run a loop: the caller and the workers.
    pub fn threads(&self) -> usize {
        self.workers + 1
    }

    /// `job(k)` for every piece `k` in `0..pieces`, each once, on any of the threads; returns when
    /// all have ended. A panic in a piece is raised here once every piece has ended. With no
    /// worker, one piece or more than `MAX_PIECES`, or the pool busy with another caller's loop,
    /// the pieces run here in order.
    pub fn run(&self, pieces: usize, job: &(dyn Fn(usize) + Sync)) {
        let caller = if self.workers > 0 && (2..=MAX_PIECES).contains(&pieces) { self.caller.try_lock().ok() } else { None };
        let Some(mut epoch) = caller else {
            (0..pieces).for_each(job);
            return;
        };
        let shared = &*self.shared;
        *epoch = epoch.wrapping_add(1);
        // SAFETY: no thread reads the job now: the last loop's pieces have all ended and the
        // claim word does not name this loop yet. The lifetime is erased for the duration of
        // this call only: the job is cleared before it returns.
        unsafe {
            *shared.job.get() = Some(std::mem::transmute::<&(dyn Fn(usize) + Sync), Job>(job));
        }
        shared.ended.store(0, Ordering::Relaxed);
        shared.claim.store(u64::from(*epoch) << 32 | (pieces as u64) << 16, Ordering::SeqCst);
        if shared.sleeping.load(Ordering::SeqCst) > 0 {
            let _bed = shared.bed.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            shared.alarm.notify_all();
        }
        shared.work_on(*epoch);
        let mut spins = 0u32;
        while shared.ended.load(Ordering::Acquire) < pieces {
            spins = spins.saturating_add(1);
            if spins < SPINS_BEFORE_SLEEP {
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
        // SAFETY: every piece has ended; no thread reads the job again.
        unsafe {
            *shared.job.get() = None;
        }
        let panic = shared.panic.lock().unwrap_or_else(std::sync::PoisonError::into_inner).take();
        drop(epoch);
        if let Some(payload) = panic {
            std::panic::resume_unwind(payload);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_piece_runs_once_on_any_thread_count() {
        for threads in [1, 2, 3] {
            let pool = Pool::new(threads);
            for pieces in [0, 1, 2, 7, 64, 1000, MAX_PIECES + 1] {
                let runs: Vec<AtomicUsize> = (0..pieces).map(|_| AtomicUsize::new(0)).collect();
                pool.run(pieces, &|k| {
                    runs[k].fetch_add(1, Ordering::Relaxed);
                });
                assert!(runs.iter().all(|r| r.load(Ordering::Relaxed) == 1), "{threads} threads, {pieces} pieces");
            }
        }
    }

    #[test]
    fn callers_at_once_and_loops_inside_loops_each_run_every_piece() {
        let pool = Pool::new(2);
        let total = AtomicUsize::new(0);
        std::thread::scope(|scope| {
            for _ in 0..4 {
                scope.spawn(|| {
                    for _ in 0..200 {
                        pool.run(8, &|_| {
                            pool.run(3, &|_| {
                                total.fetch_add(1, Ordering::Relaxed);
                            });
                        });
                    }
                });
            }
        });
        assert_eq!(total.into_inner(), 4 * 200 * 8 * 3);
    }

    #[test]
    fn a_panic_in_a_piece_reaches_the_caller_after_every_piece_ended() {
        let pool = Pool::new(2);
        let ended = AtomicUsize::new(0);
        let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            pool.run(16, &|k| {
                if k == 5 {
                    panic!("piece 5");
                }
                ended.fetch_add(1, Ordering::Relaxed);
            });
        }));
        assert!(caught.is_err());
        assert_eq!(ended.load(Ordering::Relaxed), 15);
        // The pool still works.
        let after = AtomicUsize::new(0);
        pool.run(4, &|_| {
            after.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(after.into_inner(), 4);
    }

    #[test]
    fn a_worker_asleep_wakes_for_the_next_loop() {
        let pool = Pool::new(2);
        pool.run(2, &|_| {});
        // Long enough for the worker to give up spinning and sleep.
        std::thread::sleep(std::time::Duration::from_millis(50));
        let on = Mutex::new(std::collections::HashSet::new());
        for _ in 0..50 {
            pool.run(64, &|_| {
                on.lock().expect("no panic").insert(format!("{:?}", std::thread::current().id()));
                std::thread::sleep(std::time::Duration::from_micros(50));
            });
            if on.lock().expect("no panic").len() == 2 {
                break;
            }
        }
        assert_eq!(on.lock().expect("no panic").len(), 2, "the worker took no piece");
    }
}
