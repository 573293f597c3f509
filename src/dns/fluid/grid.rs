//! The periodic staggered (MAC) grid of the gas phase.

use serde::{Deserialize, Serialize};

/// A triply periodic cube of side `l` (m) cut into `n`^3 cubic cells.
///
/// Cell (i, j, k) has its centre at ((i+1/2)dx, (j+1/2)dx, (k+1/2)dx). On this staggered
/// (Harlow-Welch MAC) grid every field is stored in an array of `cells()` values indexed by
/// [`Grid::idx`] (x fastest):
/// * `u[idx(i,j,k)]` at (i dx, (j+1/2)dx, (k+1/2)dx), the lower x-face of cell (i,j,k);
/// * `v[idx(i,j,k)]` at ((i+1/2)dx, j dx, (k+1/2)dx), the lower y-face;
/// * `w[idx(i,j,k)]` at ((i+1/2)dx, (j+1/2)dx, k dx), the lower z-face;
/// * pressure `p` and fluid volume fraction `alpha` at the cell centre.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    /// Cells per direction.
    pub n: usize,
    /// Side of the cube (m).
    pub l: f64,
}

impl Grid {
    /// The smallest grid accepted (a stencil needs at least 4 cells per period).
    pub const MIN_N: usize = 4;
    /// The largest grid accepted (memory of a 1024^3 run is beyond one machine anyway).
    pub const MAX_N: usize = 1024;

    /// A validated grid: `n` in [4, 1024], `l` finite and positive.
    pub fn new(n: usize, l: f64) -> Result<Self, super::FluidError> {
        if !(Self::MIN_N..=Self::MAX_N).contains(&n) {
            return Err(super::FluidError::invalid(
                "grid",
                n as f64,
                "cells per direction in [4, 1024]",
            ));
        }
        if !(l.is_finite() && l > 0.0) {
            return Err(super::FluidError::invalid("box", l, "box side L > 0 (m)"));
        }
        Ok(Grid { n, l })
    }

    /// Cell size dx = L / N (m).
    #[inline]
    pub fn dx(&self) -> f64 {
        self.l / self.n as f64
    }

    /// Number of cells N^3.
    #[inline]
    pub fn cells(&self) -> usize {
        self.n * self.n * self.n
    }

    /// Linear index of cell (i, j, k): i + n (j + n k).
    #[inline]
    pub fn idx(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.n * (j + self.n * k)
    }

    /// Cell volume dx^3 (m^3).
    #[inline]
    pub fn cell_volume(&self) -> f64 {
        let dx = self.dx();
        dx * dx * dx
    }

    /// The largest resolved wavenumber k_max = pi / dx (rad/m), used for k_max eta.
    #[inline]
    pub fn k_max(&self) -> f64 {
        std::f64::consts::PI / self.dx()
    }
}

/// The cell index containing position `x` on a periodic `n`^3 grid of spacing `dx`.
pub fn cell_of(x: [f64; 3], n: usize, dx: f64) -> usize {
    let c = |v: f64| ((v / dx).floor() as i64).rem_euclid(n as i64) as usize;
    c(x[0]) + n * (c(x[1]) + n * c(x[2]))
}

/// The coordinates (i, j, k) of the flat index `c = i + n (j + n k)`: shifts and masks when `n`
/// is a power of two (every preset grid), divisions otherwise; the same integers either way,
/// without a 64-bit division (tens of cycles) in the per-face kernels that call it.
#[inline(always)]
pub(crate) fn split_index(n: usize, c: usize) -> [usize; 3] {
    if n.is_power_of_two() {
        let (s, m) = (n.trailing_zeros(), n - 1);
        [c & m, (c >> s) & m, c >> (2 * s)]
    } else {
        [c % n, (c / n) % n, c / (n * n)]
    }
}

/// Coordinate `d` (0, 1, 2: i, j, k) of the flat index `c` ([`split_index`]).
#[inline(always)]
pub(crate) fn index_coord(n: usize, c: usize, d: usize) -> usize {
    if n.is_power_of_two() {
        (c >> (d as u32 * n.trailing_zeros())) & (n - 1)
    } else {
        (c / [1, n, n * n][d]) % n
    }
}

/// Periodic neighbour tables of one direction: `plus[i] = (i+1) mod n`, `minus[i] = (i-1) mod n`.
#[derive(Debug, Clone)]
pub(crate) struct Wrap {
    pub plus: Vec<usize>,
    pub minus: Vec<usize>,
}

impl Wrap {
    pub fn new(n: usize) -> Self {
        Wrap {
            plus: (0..n).map(|i| (i + 1) % n).collect(),
            minus: (0..n).map(|i| (i + n - 1) % n).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_split_is_the_division_on_any_grid() {
        for n in [1usize, 2, 6, 8, 12, 32, 48, 128] {
            for c in (0..n * n * n).step_by(7).chain([n * n * n - 1]) {
                let want = [c % n, (c / n) % n, c / (n * n)];
                assert_eq!(split_index(n, c), want, "n = {n}, c = {c}");
                for (d, w) in want.iter().enumerate() {
                    assert_eq!(index_coord(n, c, d), *w, "n = {n}, c = {c}, d = {d}");
                }
            }
        }
    }

    #[test]
    fn index_is_x_fastest_and_geometry_consistent() {
        let g = Grid::new(8, 0.008).unwrap();
        assert_eq!(g.idx(1, 0, 0), 1);
        assert_eq!(g.idx(0, 1, 0), 8);
        assert_eq!(g.idx(0, 0, 1), 64);
        assert_eq!(g.cells(), 512);
        assert!((g.dx() - 0.001).abs() < 1e-18);
        assert!((g.k_max() - std::f64::consts::PI * 1000.0).abs() < 1e-9);
    }

    #[test]
    fn rejects_bad_grids_with_named_field() {
        let e = Grid::new(2, 1.0).unwrap_err().to_string();
        assert!(e.contains("grid") && e.contains('2'), "{e}");
        let e = Grid::new(16, -1.0).unwrap_err().to_string();
        assert!(e.contains("box") && e.contains("-1"), "{e}");
    }

    #[test]
    fn wrap_tables() {
        let w = Wrap::new(4);
        assert_eq!(w.plus, vec![1, 2, 3, 0]);
        assert_eq!(w.minus, vec![3, 0, 1, 2]);
    }
}
