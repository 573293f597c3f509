//! Restart continues bit for bit; the answer does not depend on the number of threads.

use gtab::dns::fluid::spinup;
use gtab::dns::fluid::{CouplingSource, FluidParams, FluidSolver, FluidState, Grid};
use gtab::util::threads::with_threads;

fn advance(solver: &mut FluidSolver, s: &mut FluidState, steps: usize) {
    for _ in 0..steps {
        let dt = solver.stable_dt(s, None);
        solver.step(s, &CouplingSource::none(), dt).unwrap();
    }
}

#[test]
fn restart_from_checkpoint_continues_bit_for_bit() {
    let grid = Grid::new(16, 8e-3).unwrap();
    let p = FluidParams::default();
    let mut solver = FluidSolver::new(&grid, &p).unwrap();
    let mut s = spinup::initial_state(&mut solver, 11, 3.0);
    advance(&mut solver, &mut s, 10);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("turb.chk");
    s.save(&path).unwrap();
    advance(&mut solver, &mut s, 15);
    // A fresh solver (new process) from the checkpoint.
    let mut solver2 = FluidSolver::new(&grid, &p).unwrap();
    let mut r = FluidState::load(&path).unwrap();
    advance(&mut solver2, &mut r, 15);
    assert_eq!(r, s, "restarted run differs");
}

#[test]
fn same_answer_on_one_and_two_threads() {
    let run = |threads: usize| {
        with_threads(threads, || {
            let grid = Grid::new(16, 8e-3).unwrap();
            let p = FluidParams::default();
            let mut solver = FluidSolver::new(&grid, &p).unwrap();
            let mut s = spinup::initial_state(&mut solver, 12, 3.0);
            advance(&mut solver, &mut s, 12);
            let st = solver.statistics(&s);
            (s, st)
        })
    };
    let (a, sa) = run(1);
    let (b, sb) = run(2);
    assert_eq!(a, b);
    assert_eq!(sa, sb);
}
