//! The resolved-stress divergence div(tau) = -grad(p)/rho + nu lap(u) + (nu/3) grad(div u) of
//! (2.2) on single faces: the kernel of [`FluidSolver::stress_divergence_at`], which the
//! coupling also calls for a face its frozen region does not hold, so a face has one value
//! whichever path computes it (the same sums in the same order).
//!
//! [`FluidSolver::stress_divergence_at`]: super::FluidSolver::stress_divergence_at

use super::grid::Wrap;
use super::state::FluidState;

/// div(tau) on the faces of one fluid state (the lower x, y and z faces of a cell share its
/// index).
#[derive(Clone, Copy)]
pub struct StressKernel<'a> {
    n: usize,
    /// nu / dx^2.
    lap: f64,
    /// nu / (3 dx).
    gd: f64,
    /// 1 / dx.
    cdiv: f64,
    /// 1 / (rho dx).
    cp: f64,
    /// Whether alpha differs from 1 somewhere (else div u = 0 and its term is skipped).
    var: bool,
    wrap: &'a Wrap,
    state: &'a FluidState,
}

impl std::fmt::Debug for StressKernel<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StressKernel")
            .field("n", &self.n)
            .field("var", &self.var)
            .finish()
    }
}

impl<'a> StressKernel<'a> {
    /// The kernel on `state` (mesh spacing `dx`, viscosity `nu`, density `rho`); `var`: alpha
    /// differs from 1 somewhere in `state`.
    pub(crate) fn new(
        state: &'a FluidState,
        wrap: &'a Wrap,
        dx: f64,
        nu: f64,
        rho: f64,
        var: bool,
    ) -> Self {
        let idx = 1.0 / dx;
        StressKernel {
            n: state.grid.n,
            lap: nu * idx * idx,
            gd: nu * idx / 3.0,
            cdiv: 1.0 / dx,
            cp: (1.0 / rho) / dx,
            var,
            wrap,
            state,
        }
    }

    #[inline(always)]
    fn at(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.n * (j + self.n * k)
    }

    /// div u at a cell, as `momentum::divergence` computes it.
    #[inline(always)]
    fn divu(&self, i: usize, j: usize, k: usize) -> f64 {
        let (w, s) = (self.wrap, self.state);
        let (ip, jp, kp) = (w.plus[i], w.plus[j], w.plus[k]);
        let c = self.at(i, j, k);
        self.cdiv
            * (s.u[self.at(ip, j, k)] - s.u[c] + s.v[self.at(i, jp, k)] - s.v[c]
                + s.w[self.at(i, j, kp)]
                - s.w[c])
    }

    /// The cell's coordinates and periodic neighbours.
    #[inline(always)]
    fn neighbours(&self, c: usize) -> Neighbours {
        let (n, w) = (self.n, self.wrap);
        let [i, j, k] = super::grid::split_index(n, c);
        Neighbours {
            c,
            ijk: [i, j, k],
            plus: [w.plus[i], w.plus[j], w.plus[k]],
            minus: [w.minus[i], w.minus[j], w.minus[k]],
        }
    }

    /// div u of the cell (0 when alpha is 1 everywhere: its term is skipped).
    #[inline(always)]
    fn cell_divu(&self, nb: &Neighbours) -> f64 {
        if self.var {
            let [i, j, k] = nb.ijk;
            self.divu(i, j, k)
        } else {
            0.0
        }
    }

    /// Component `d` of div(tau) on the lower `d`-face of the cell `nb`, given its div u `d0`.
    #[inline(always)]
    fn face(&self, nb: &Neighbours, d: usize, d0: f64) -> f64 {
        let s = self.state;
        let ([i, j, k], [ip, jp, kp], [im, jm, km], c) = (nb.ijk, nb.plus, nb.minus, nb.c);
        let a = [&s.u, &s.v, &s.w][d];
        let mut v = self.lap
            * (a[self.at(ip, j, k)]
                + a[self.at(im, j, k)]
                + a[self.at(i, jp, k)]
                + a[self.at(i, jm, k)]
                + a[self.at(i, j, kp)]
                + a[self.at(i, j, km)]
                - 6.0 * a[c]);
        if self.var {
            let lower_div = match d {
                0 => self.divu(im, j, k),
                1 => self.divu(i, jm, k),
                _ => self.divu(i, j, km),
            };
            v += self.gd * (d0 - lower_div);
        }
        let lower = [self.at(im, j, k), self.at(i, jm, k), self.at(i, j, km)][d];
        v -= self.cp * (s.p[c] - s.p[lower]);
        v
    }

    /// The three components on the lower faces of cell `c`.
    #[inline]
    pub fn cell(&self, c: usize) -> [f64; 3] {
        let nb = self.neighbours(c);
        let d0 = self.cell_divu(&nb);
        [
            self.face(&nb, 0, d0),
            self.face(&nb, 1, d0),
            self.face(&nb, 2, d0),
        ]
    }

    /// Component `d` on the lower `d`-face of cell `c` alone (the value [`Self::cell`] gives).
    #[inline]
    pub fn component(&self, c: usize, d: usize) -> f64 {
        let nb = self.neighbours(c);
        self.face(&nb, d, self.cell_divu(&nb))
    }
}

/// A cell's index, coordinates and periodic neighbours' coordinates.
struct Neighbours {
    c: usize,
    ijk: [usize; 3],
    plus: [usize; 3],
    minus: [usize; 3],
}
