//! A fixed team of threads that steps the particles together, meeting at spinning barriers.
//!
//! Why not rayon's parallel iterators here: a sub-step of a 5484-particle aggregate is ~1 ms of
//! work split into a handful of phases, and a rayon worker that finds no work for a few tens of
//! microseconds goes to sleep. Waking it again costs about as much as the phase it was woken
//! for on this kind of virtual machine (BENCHMARKS.md, "Why the particle phase did not scale"),
//! so the second core never helped the particles. A team runs the whole advance of one fluid
//! step as one job per thread ([`run`]); its members wait for each other at [`Team::barrier`],
//! spinning, so a phase starts within a microsecond on every core.
//!
//! Each phase splits its items into fixed contiguous ranges ([`Team::range`]); every item's
//! arithmetic is the same whichever member does it, so results do not depend on the team size.
//! Shared outputs are written through [`SharedSlice`], whose contract is that between two
//! barriers the members write disjoint ranges and read nothing another member writes.

use std::marker::PhantomData;
use std::ops::Range;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// One member's view of the team: its index, the team's size and the shared barrier.
#[derive(Debug)]
pub struct Team<'a> {
    index: usize,
    size: usize,
    barrier: &'a SpinBarrier,
}

impl<'a> Team<'a> {
    /// A team of one (the calling thread alone; barriers return at once).
    pub fn solo(barrier: &'a SpinBarrier) -> Self {
        Team {
            index: 0,
            size: 1,
            barrier,
        }
    }

    /// This member's index, 0..size.
    pub fn index(&self) -> usize {
        self.index
    }

    /// Number of members.
    pub fn size(&self) -> usize {
        self.size
    }

    /// True for member 0, which does the work that is not split.
    pub fn is_leader(&self) -> bool {
        self.index == 0
    }

    /// Waits until every member has arrived; also orders memory (what a member wrote before
    /// the barrier is visible to all after it).
    pub fn barrier(&self) {
        if self.size > 1 {
            self.barrier.wait();
        }
    }

    /// This member's share of `0..n` in contiguous ranges (the first `n % size` members get one
    /// more item).
    pub fn range(&self, n: usize) -> Range<usize> {
        share(n, self.size, self.index)
    }
}

/// Member `index`'s share of `0..n` split into `size` contiguous ranges.
pub fn share(n: usize, size: usize, index: usize) -> Range<usize> {
    let base = n / size;
    let extra = n % size;
    let start = index * base + index.min(extra);
    let len = base + usize::from(index < extra);
    start..start + len
}

/// A reusable barrier for a fixed number of threads that spins (then yields) instead of
/// sleeping: the phases it separates are microseconds to milliseconds long.
#[derive(Debug)]
pub struct SpinBarrier {
    size: usize,
    arrived: AtomicUsize,
    generation: AtomicUsize,
    /// Set when a member panicked: the others leave their barrier (panicking too) instead of
    /// waiting for it for ever.
    poisoned: AtomicBool,
}

impl SpinBarrier {
    /// A barrier for `size` threads.
    pub fn new(size: usize) -> Self {
        SpinBarrier {
            size: size.max(1),
            arrived: AtomicUsize::new(0),
            generation: AtomicUsize::new(0),
            poisoned: AtomicBool::new(false),
        }
    }

    /// Blocks until `size` threads have called `wait` in this generation.
    pub fn wait(&self) {
        let generation = self.generation.load(Ordering::Acquire);
        if self.arrived.fetch_add(1, Ordering::AcqRel) + 1 == self.size {
            self.arrived.store(0, Ordering::Relaxed);
            self.generation
                .store(generation.wrapping_add(1), Ordering::Release);
            return;
        }
        let mut spins = 0u32;
        while self.generation.load(Ordering::Acquire) == generation {
            if self.poisoned.load(Ordering::Relaxed) {
                panic!("another member of the particle team panicked");
            }
            if spins < 1 << 16 {
                std::hint::spin_loop();
                spins += 1;
            } else {
                // Another member is descheduled (an oversubscribed machine): let it run.
                std::thread::yield_now();
            }
        }
    }
}

/// Runs `work` on a team of `size` threads of the current rayon pool (one job per thread,
/// `rayon::broadcast`), or on the calling thread alone when `size` is 1. Every member gets the
/// same closure; they differ by [`Team::index`]. Returns member 0's result.
///
/// `size` must not exceed the pool's thread count (members wait for each other: more members
/// than threads would never meet); it is clamped to it.
///
/// One team at a time in the process: members spin while they wait, so two teams sharing a pool
/// could each hold a thread the other waits for. A call made while another team runs (several
/// solvers stepped from several threads) runs on its calling thread alone, with the same bits.
pub fn run<R: Send>(size: usize, work: impl Fn(&Team) -> R + Sync) -> R {
    let size = size.clamp(1, rayon::current_num_threads());
    let _active = if size > 1 { TeamActive::take() } else { None };
    if size == 1 || _active.is_none() {
        let b = SpinBarrier::new(1);
        return work(&Team::solo(&b));
    }
    let barrier = SpinBarrier::new(size);
    let mut results = rayon::broadcast(|ctx| {
        let index = ctx.index();
        if index >= size {
            return None;
        }
        let team = Team {
            index,
            size,
            barrier: &barrier,
        };
        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| work(&team))) {
            Ok(r) => Some(r),
            Err(p) => {
                barrier.poisoned.store(true, Ordering::Relaxed);
                std::panic::resume_unwind(p)
            }
        }
    });
    results.swap_remove(0).expect("member 0 always runs")
}

/// Whether a team is running in this process.
static TEAM_RUNNING: AtomicBool = AtomicBool::new(false);

/// The right to run a team, released on drop.
struct TeamActive;

impl TeamActive {
    fn take() -> Option<TeamActive> {
        TEAM_RUNNING
            .compare_exchange(false, true, Ordering::Acquire, Ordering::Relaxed)
            .ok()
            .map(|_| TeamActive)
    }
}

impl Drop for TeamActive {
    fn drop(&mut self) {
        TEAM_RUNNING.store(false, Ordering::Release);
    }
}

/// A slice shared by the members of a team, each writing its own part between barriers.
#[derive(Debug)]
pub struct SharedSlice<'a, T> {
    ptr: *mut T,
    len: usize,
    _borrow: PhantomData<&'a mut [T]>,
}

// SAFETY: the slice is only reached through the unsafe accessors below, whose contract (disjoint
// writes, no read of what another member writes, between barriers) rules out data races.
unsafe impl<T: Send> Send for SharedSlice<'_, T> {}
unsafe impl<T: Send> Sync for SharedSlice<'_, T> {}

impl<'a, T> SharedSlice<'a, T> {
    /// Shares `s` for the lifetime of the borrow.
    pub fn new(s: &'a mut [T]) -> Self {
        SharedSlice {
            ptr: s.as_mut_ptr(),
            len: s.len(),
            _borrow: PhantomData,
        }
    }

    /// Length.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether it is empty.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The items in `r`, to write.
    ///
    /// # Safety
    /// Until the next barrier no other member may read or write any item of `r`.
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn part_mut(&self, r: Range<usize>) -> &mut [T] {
        assert!(
            r.start <= r.end && r.end <= self.len,
            "range {r:?} of {}",
            self.len
        );
        // SAFETY: in bounds (checked); exclusive by the caller's contract.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(r.start), r.end - r.start) }
    }

    /// All items, to read.
    ///
    /// # Safety
    /// Until the next barrier no member may write any item.
    pub unsafe fn all(&self) -> &[T] {
        // SAFETY: the borrow is live for 'a; no writer by the caller's contract.
        unsafe { std::slice::from_raw_parts(self.ptr, self.len) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shares_cover_the_range_once_in_order() {
        for n in [0usize, 1, 5, 64, 1001] {
            for size in 1..=5 {
                let mut next = 0;
                for i in 0..size {
                    let r = share(n, size, i);
                    assert_eq!(r.start, next);
                    assert!(r.len() <= n / size + 1);
                    next = r.end;
                }
                assert_eq!(next, n);
            }
        }
    }

    #[test]
    fn team_phases_see_each_others_writes() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        let n = 10_000;
        let mut a = vec![0u64; n];
        let mut b = vec![0u64; n];
        let total = pool.install(|| {
            let sa = SharedSlice::new(&mut a);
            let sb = SharedSlice::new(&mut b);
            run(3, |team| {
                let mut sum = 0;
                for round in 0..50u64 {
                    let r = team.range(n);
                    // SAFETY: disjoint ranges between barriers.
                    for (k, x) in unsafe { sa.part_mut(r.clone()) }.iter_mut().enumerate() {
                        *x = (r.start + k) as u64 + round;
                    }
                    team.barrier();
                    // every member reads all of a (written by all) and writes its part of b
                    let all = unsafe { sa.all() };
                    let r2 = team.range(n);
                    for (k, x) in unsafe { sb.part_mut(r2.clone()) }.iter_mut().enumerate() {
                        *x = all[n - 1 - (r2.start + k)];
                    }
                    team.barrier();
                    sum = unsafe { sb.all() }.iter().sum::<u64>();
                    team.barrier();
                }
                sum
            })
        });
        let expect: u64 = (0..n as u64).map(|x| x + 49).sum();
        assert_eq!(total, expect);
        assert_eq!(b[0], (n - 1) as u64 + 49);
    }

    #[test]
    fn concurrent_teams_do_not_deadlock_and_agree() {
        // Four threads each run teams of 2 on the one global-size pool at once: all finish,
        // with the sums a team of one gives.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let n = 4096;
        let one = |team: &Team, v: &SharedSlice<u64>| {
            let r = team.range(n);
            for (k, x) in unsafe { v.part_mut(r.clone()) }.iter_mut().enumerate() {
                *x = ((r.start + k) as u64).wrapping_mul(2654435761) % 1000;
            }
            team.barrier();
            unsafe { v.all() }.iter().sum::<u64>()
        };
        let expect = {
            let mut v = vec![0u64; n];
            let s = SharedSlice::new(&mut v);
            run(1, |t| one(t, &s))
        };
        std::thread::scope(|sc| {
            for _ in 0..4 {
                sc.spawn(|| {
                    for _ in 0..50 {
                        let mut v = vec![0u64; n];
                        let s = SharedSlice::new(&mut v);
                        let got = pool.install(|| run(2, |t| one(t, &s)));
                        assert_eq!(got, expect);
                    }
                });
            }
        });
    }
}
