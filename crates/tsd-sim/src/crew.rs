//! The helper threads of one [`crate::BatchEnv`]: a queue of items shared by the calling
//! thread and `n` helpers, for batch steps of tens of microseconds.
//!
//! A batch step of 16 SLE envs is about 120 µs of work. Handed to rayon's pool, every step
//! sent its worker to sleep and woke it again, and the calling thread (outside the pool) slept
//! on a latch until the worker was done: about 2.4 context switches per batch step
//! (`perf stat`), and 2 threads gave 1.4–1.66× one thread where two independent processes give
//! 1.9–2.0× (docs/results.md, "One batch stepper"). A crew's helpers wait for the next call by
//! spinning for [`SPIN`] before they park, and the caller waits for the end of the helpers'
//! last items by spinning too, so back-to-back batch steps cost no context switch.
//!
//! The items are moved (boxed) into the queues and back, so no thread borrows another's data
//! and no `unsafe` is needed; the price is that items must be `'static`. Every thread has its
//! own queue, filled with the items it worked on in the previous call (an env's world is then
//! still in that core's cache), and takes from its front; a thread whose queue is empty takes
//! from the back of another's, so slow items (resets, near-wall steps) still balance out. A
//! panic while working on an item
//! is caught where it happens, the item is handed back with it, and [`Crew::run`] raises it
//! again on the calling thread once every item is back.

use std::collections::VecDeque;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

/// How long an idle helper spins for the next call before it parks: longer than the gap
/// between two batch steps of a training loop or of a Python vector env (a forward pass, the
/// Python side: 10–100 µs), short enough that an idle batch costs next to nothing.
pub const SPIN: Duration = Duration::from_micros(200);

/// What a call does to each item.
pub type Work<T, R> = fn(&mut T) -> R;

/// An item back from the queue: its index, the item, and what the work returned (or the
/// panic it raised).
type Done<T, R> = (usize, Box<T>, thread::Result<R>);

/// A thread's queue of items, each with its index.
type Queue<T> = Mutex<VecDeque<(usize, Box<T>)>>;

struct Shared<T, R> {
    /// Incremented by the caller for every call (and for shutdown).
    epoch: AtomicU64,
    /// Helpers that have finished the current call.
    done: AtomicUsize,
    /// Helpers that take part in the current call (the others only report done).
    participants: AtomicUsize,
    shutdown: AtomicBool,
    /// Helper `i` is parked, or about to park, and needs an unpark for the next call.
    sleeping: Vec<AtomicBool>,
    /// Queue `0` is the caller's, queue `1 + i` helper `i`'s.
    queues: Vec<Queue<T>>,
    /// What the helpers did: each item with the queue of the thread that worked on it.
    finished: Mutex<Vec<(Done<T, R>, usize)>>,
    work: Work<T, R>,
}

fn lock<X>(m: &Mutex<X>) -> MutexGuard<'_, X> {
    // Nothing panics while holding these locks (the work runs outside them).
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// `n` helper threads that work through a queue of items beside the calling thread.
pub struct Crew<T, R> {
    shared: Arc<Shared<T, R>>,
    threads: Vec<JoinHandle<()>>,
    /// The thread (queue) that worked on item `i` in the last call.
    home: Vec<usize>,
}

impl<T: Send + 'static, R: Send + 'static> Crew<T, R> {
    /// A crew of `helpers` threads (named `tsd-batch-<i>`) that apply `work` to items.
    pub fn new(helpers: usize, work: Work<T, R>) -> std::io::Result<Crew<T, R>> {
        let shared = Arc::new(Shared {
            epoch: AtomicU64::new(0),
            done: AtomicUsize::new(0),
            participants: AtomicUsize::new(0),
            shutdown: AtomicBool::new(false),
            sleeping: (0..helpers).map(|_| AtomicBool::new(false)).collect(),
            queues: (0..=helpers).map(|_| Mutex::new(VecDeque::new())).collect(),
            finished: Mutex::new(Vec::new()),
            work,
        });
        let mut crew = Crew {
            shared,
            threads: Vec::with_capacity(helpers),
            home: Vec::new(),
        };
        for i in 0..helpers {
            let s = Arc::clone(&crew.shared);
            let t = thread::Builder::new()
                .name(format!("tsd-batch-{i}"))
                .spawn(move || helper_loop(&s, i))?; // `crew` drops (and stops) the others
            crew.threads.push(t);
        }
        Ok(crew)
    }

    /// Number of helper threads.
    pub fn helpers(&self) -> usize {
        self.threads.len()
    }

    /// Apply the work to every item, on the calling thread and on `participants` helpers (at
    /// most [`Crew::helpers`]); returns the items with their results, in index order. A panic
    /// of the work is raised here, after every item is back in `items` (the items are never
    /// lost).
    pub fn run(&mut self, participants: usize, items: &mut Vec<Box<T>>) -> Vec<R> {
        let s = &*self.shared;
        let work = s.work;
        let n = self.threads.len();
        let count = items.len();
        let mut mine: Vec<Done<T, R>> = Vec::with_capacity(count);
        let participants = participants.min(n);
        if participants == 0 {
            for (i, mut item) in items.drain(..).enumerate() {
                let r = catch_unwind(AssertUnwindSafe(|| work(&mut item)));
                mine.push((i, item, r));
            }
        } else {
            let queues = participants + 1;
            if self.home.len() != count || self.home.iter().any(|&q| q >= queues) {
                // Contiguous shares to start with.
                self.home = (0..count).map(|i| i * queues / count.max(1)).collect();
            }
            for (i, item) in items.drain(..).enumerate() {
                lock(&s.queues[self.home[i]]).push_back((i, item));
            }
            s.done.store(0, Ordering::Relaxed);
            s.participants.store(participants, Ordering::Relaxed);
            s.epoch.fetch_add(1, Ordering::SeqCst);
            for (i, t) in self.threads.iter().enumerate() {
                if s.sleeping[i].load(Ordering::SeqCst) {
                    t.thread().unpark();
                }
            }
            while let Some((i, mut item)) = take(s, 0, queues) {
                let r = catch_unwind(AssertUnwindSafe(|| work(&mut item)));
                self.home[i] = 0;
                mine.push((i, item, r));
            }
            wait_for(|| s.done.load(Ordering::Acquire) >= n);
            for (done, q) in lock(&s.finished).drain(..) {
                self.home[done.0] = q;
                mine.push(done);
            }
        }
        mine.sort_unstable_by_key(|(i, _, _)| *i);
        let mut results = Vec::with_capacity(count);
        let mut panic = None;
        for (_, item, r) in mine {
            items.push(item);
            match r {
                Ok(r) => results.push(r),
                Err(p) => panic = panic.or(Some(p)),
            }
        }
        if let Some(p) = panic {
            resume_unwind(p);
        }
        results
    }
}

impl<T, R> Drop for Crew<T, R> {
    fn drop(&mut self) {
        let s = &*self.shared;
        s.shutdown.store(true, Ordering::SeqCst);
        s.epoch.fetch_add(1, Ordering::SeqCst);
        for t in &self.threads {
            t.thread().unpark();
        }
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

/// The next item for the thread of queue `own`: the front of its own queue, else the back of
/// another's (of `queues` in use).
fn take<T, R>(s: &Shared<T, R>, own: usize, queues: usize) -> Option<(usize, Box<T>)> {
    if let Some(x) = lock(&s.queues[own]).pop_front() {
        return Some(x);
    }
    (1..queues).find_map(|k| lock(&s.queues[(own + k) % queues]).pop_back())
}

/// Spin until `ready()`, yielding the core now and then (the wait is microseconds).
fn wait_for(ready: impl Fn() -> bool) {
    let mut spins = 0u32;
    while !ready() {
        spins = spins.wrapping_add(1);
        if spins.is_multiple_of(1024) {
            thread::yield_now();
        } else {
            std::hint::spin_loop();
        }
    }
}

fn helper_loop<T, R>(s: &Shared<T, R>, i: usize) {
    let mut seen = 0u64;
    loop {
        // Wait for the next call: spin for SPIN, then park until unparked.
        let mut since = Instant::now();
        let mut spins = 0u32;
        loop {
            let e = s.epoch.load(Ordering::Acquire);
            if e != seen {
                seen = e;
                break;
            }
            spins = spins.wrapping_add(1);
            if spins.is_multiple_of(256) && since.elapsed() >= SPIN {
                s.sleeping[i].store(true, Ordering::SeqCst);
                // Either the caller sees `sleeping` and unparks, or we see its new epoch.
                if s.epoch.load(Ordering::SeqCst) == seen {
                    thread::park();
                }
                s.sleeping[i].store(false, Ordering::SeqCst);
                since = Instant::now();
            } else {
                std::hint::spin_loop();
            }
        }
        if s.shutdown.load(Ordering::SeqCst) {
            return;
        }
        let participants = s.participants.load(Ordering::Relaxed);
        if i < participants {
            let mut done = Vec::new();
            while let Some((k, mut item)) = take(s, 1 + i, participants + 1) {
                let r = catch_unwind(AssertUnwindSafe(|| (s.work)(&mut item)));
                done.push(((k, item, r), 1 + i));
            }
            lock(&s.finished).append(&mut done);
        }
        s.done.fetch_add(1, Ordering::Release);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn double(x: &mut u64) -> u64 {
        *x *= 2;
        *x + 1
    }

    fn double_but_not_13(x: &mut u64) -> u64 {
        assert!(*x != 13, "13 is unlucky");
        double(x)
    }

    #[test]
    fn every_item_is_worked_once_and_comes_back_in_order() {
        let mut crew = Crew::new(2, double).unwrap();
        for participants in [0, 1, 2, 5] {
            for n in [0, 1, 3, 40] {
                let mut items: Vec<Box<u64>> = (0..n).map(Box::new).collect();
                let r = crew.run(participants, &mut items);
                let values: Vec<u64> = items.iter().map(|b| **b).collect();
                assert_eq!(values, (0..n).map(|x| 2 * x).collect::<Vec<_>>());
                assert_eq!(r, (0..n).map(|x| 2 * x + 1).collect::<Vec<_>>());
            }
        }
    }

    #[test]
    fn a_parked_helper_is_woken_by_the_next_call() {
        let mut crew = Crew::new(1, double).unwrap();
        let mut items: Vec<Box<u64>> = (0..64).map(Box::new).collect();
        for round in 1..=3u32 {
            // Long enough for the helper to give up spinning and park.
            thread::sleep(SPIN * 5);
            crew.run(1, &mut items);
            assert_eq!(*items[1], 2u64.pow(round));
        }
    }

    #[test]
    fn a_panic_reaches_the_caller_with_every_item_back_and_the_crew_still_works() {
        let mut crew = Crew::new(2, double_but_not_13).unwrap();
        let mut items: Vec<Box<u64>> = (0..40).map(Box::new).collect();
        let r = catch_unwind(AssertUnwindSafe(|| crew.run(2, &mut items)));
        assert!(r.is_err());
        assert_eq!(items.len(), 40);
        assert_eq!(*items[13], 13);
        *items[13] = 1;
        crew.run(2, &mut items);
        assert_eq!(*items[2], 8);
    }
}
