//! The implicit-diffusion kernel's 1-D factor as two first-order recursions.
//!
//! One backward-Euler step of the diffusion along an axis solves T y = x with the periodic
//! tridiagonal T = (1 + 2b) - b (S + S^-1), b = (sigma^2/2)/dx^2 and S the shift by one cell.
//! T factorises exactly as
//!
//! ```text
//! T = (b / rho) (1 - rho S) (1 - rho S^-1),   rho + 1/rho = 2 + 1/b,   0 <= rho < 1,
//! ```
//!
//! so y follows from a causal and an anti-causal recursion, each one multiply and one add per
//! value, whatever the filter width:
//!
//! ```text
//! w_p = x_p + rho w_{p-1}               (forward)
//! y_p = c w_p + rho y_{p+1},  c = rho / b = (1 - rho)^2     (backward)
//! ```
//!
//! The impulse response is c rho^|j| / (1 - rho^2) on the infinite lattice and sums to one; it
//! is the same kernel the tap convolution applies, which had to visit its ~2 r + 1 taps per
//! value (r = 28 at the paper's delta_f = 8 d_p on the 128^3 mesh). This is how NGA2 applies its
//! filter (tridiagonal solves along x, y and z).
//!
//! The support: data inside the box `m` give values within the filter's reach (the box widened
//! by r cells, where rho^r has fallen below 1e-15). Along a line whose reach is not the whole
//! line, the recursions start from zero at the reach's ends (what they leave out is below
//! rho^r relative to the data, as the truncated taps did); along a line the reach covers, each
//! recursion is first run, without writing, over enough cells before (after) the line's start
//! for its periodic images to have decayed below 1e-17 relative. Every value is a fixed sequence
//! of multiplies and adds along its line (never fused), so the result is independent of the
//! thread count and the vector width; the y and z passes run the recursion on whole x-rows at
//! once.

use super::{AxisMasks, Isa, runs_are_zero, runs_of};
use rayon::prelude::*;

/// The recursion coefficients of one axis (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Recursion {
    /// The root rho of the factorisation, in [0, 1).
    rho: f64,
    /// The backward pass's gain c = (1 - rho)^2.
    c: f64,
    /// Cells run without writing before a line the reach covers: rho^warmup < 1e-17.
    warmup: usize,
}

impl Recursion {
    /// The recursion for the diffusion number `b` = (sigma^2 / 2) / dx^2 >= 0.
    pub(super) fn new(b: f64) -> Self {
        // the small root written without the cancellation of (1 + 2b - sqrt(1 + 4b)) / (2b)
        let rho = 2.0 * b / (1.0 + 2.0 * b + (1.0 + 4.0 * b).sqrt());
        let warmup = if rho > 0.0 {
            ((1e-17f64).ln() / rho.ln()).ceil() as usize
        } else {
            0
        };
        Recursion {
            rho,
            c: (1.0 - rho) * (1.0 - rho),
            warmup,
        }
    }

    /// The filter of a field that is zero outside the box `m`, whose reach is `reach`: along x,
    /// then y, then z, each over the cells the data and the recursion reach.
    pub(super) fn apply_within(
        &self,
        field: &mut [f64],
        m: &AxisMasks,
        reach: &AxisMasks,
        isa: Isa,
    ) {
        let n = m.m[0].len();
        let [mx, my, mz] = &m.m;
        let (x_lines, y_lines, z_lines) =
            (lines(&reach.m[0]), lines(&reach.m[1]), lines(&reach.m[2]));
        let x_runs = runs_of(&reach.m[0]);
        let box_rows: Vec<usize> = (0..n).filter(|&j| my[j]).collect();
        let box_x = runs_of(mx);
        // x then y, plane by plane of the box (a plane stays in cache for both): x along each
        // lane of the box that holds data, one value at a time; y along j on whole x-runs of
        // the reach at once
        field
            .par_chunks_mut(n * n)
            .enumerate()
            .filter(|(k, _)| mz[*k])
            .for_each_init(XScratch::default, |xs, (_, plane)| {
                // the lanes that hold data, four at a time: four independent recursions in
                // one loop overlap their latencies, each with its own lane's arithmetic
                xs.live.clear();
                xs.live.extend(
                    box_rows
                        .iter()
                        .copied()
                        .filter(|&j| !runs_are_zero(&plane[n * j..n * (j + 1)], &box_x)),
                );
                for group in xs.live.chunks(4) {
                    // a short last group rides along with zero lanes, which stay zero
                    let lane = |l: usize| group.get(l).copied();
                    xs.lanes.resize(n, [0.0; 4]);
                    for (i, v) in xs.lanes.iter_mut().enumerate() {
                        *v = std::array::from_fn(|l| lane(l).map_or(0.0, |j| plane[n * j + i]));
                    }
                    for line in &x_lines {
                        self.run_lanes4(&mut xs.lanes, *line);
                    }
                    for (i, v) in xs.lanes.iter().enumerate() {
                        for (l, &j) in group.iter().enumerate() {
                            plane[n * j + i] = v[l];
                        }
                    }
                }
                let s = &mut xs.row;
                for &(a, b) in &x_runs {
                    s.resize(b - a, 0.0);
                    for line in &y_lines {
                        // SAFETY: rows of this task's plane, n apart, b - a wide.
                        let rows = unsafe { Rows::new(plane.as_mut_ptr().add(a), n, b - a, n) };
                        self.run(&rows, *line, s, isa);
                    }
                }
            });
        // z: per row j of the reach, whole x-runs at once along k (the rows of one j are this
        // task's alone)
        let rows_y: Vec<usize> = (0..n).filter(|&j| reach.m[1][j]).collect();
        let base = SharedField(field.as_mut_ptr(), field.len());
        rows_y.par_iter().for_each_init(Vec::new, |s, &j| {
            for &(a, b) in &x_runs {
                s.resize(b - a, 0.0);
                for line in &z_lines {
                    let first = base.span(n * j + a, (n - 1) * n * n + (b - a));
                    // SAFETY: the rows (j, k) for every k, x in [a, b): in bounds (checked by
                    // `span`), and no other task touches row j.
                    let rows = unsafe { Rows::new(first, n * n, b - a, n) };
                    self.run(&rows, *line, s, isa);
                }
            }
        });
    }

    /// The positions of the forward pass along `line` of an axis of `n` cells, each with
    /// whether the pass writes there (not in the warm-up of a periodic line).
    fn forward(&self, line: Line, n: usize) -> impl Iterator<Item = (usize, bool)> {
        let warm = if line.periodic { self.warmup } else { 0 };
        let at = move |t: usize| wrap(line.start + t, n);
        (0..warm)
            .map(move |t| (at(n - warm % n + t), false))
            .chain((0..line.len).map(move |t| (at(t), true)))
    }

    /// The positions of the backward pass, as [`Recursion::forward`].
    fn backward(&self, line: Line, n: usize) -> impl Iterator<Item = (usize, bool)> {
        let warm = if line.periodic { self.warmup } else { 0 };
        let at = move |t: usize| wrap(line.start + t, n);
        (0..warm)
            .rev()
            .map(move |t| (at(line.len + t), false))
            .chain((0..line.len).rev().map(move |t| (at(t), true)))
    }

    /// Both recursions along `line` of four lanes at once, interleaved (`lanes[p][l]` is value
    /// p of lane l): each lane's values are the arithmetic of [`Recursion::run`] with rows one
    /// value wide (1 x = x exactly), four independent recursions whose latencies overlap.
    fn run_lanes4(&self, lanes: &mut [[f64; 4]], line: Line) {
        let (rho, c) = (self.rho, self.c);
        let n = lanes.len();
        let mut s = [0.0; 4];
        for (p, write) in self.forward(line, n) {
            let x = lanes[p];
            for l in 0..4 {
                s[l] = x[l] + rho * s[l];
            }
            if write {
                lanes[p] = s;
            }
        }
        s = [0.0; 4];
        for (p, write) in self.backward(line, n) {
            let x = lanes[p];
            for l in 0..4 {
                s[l] = c * x[l] + rho * s[l];
            }
            if write {
                lanes[p] = s;
            }
        }
    }

    /// Both recursions along `line` over `rows` (each `rows.width` wide), `s` the state row.
    fn run(&self, rows: &Rows, line: Line, s: &mut [f64], isa: Isa) {
        let rho = self.rho;
        let mut pass = |g: f64, order: &mut dyn Iterator<Item = (usize, bool)>| {
            s.fill(0.0);
            for (p, write) in order {
                // SAFETY: `rows` guarantees exclusive, in-bounds rows.
                let x = unsafe { rows.row(p) };
                step(isa, s, x, g, rho, write);
            }
        };
        // forward: w_p = x_p + rho w_{p-1}; backward: y_p = c w_p + rho y_{p+1}
        pass(1.0, &mut self.forward(line, rows.n));
        pass(self.c, &mut self.backward(line, rows.n));
    }
}

/// One task's scratch of the x and y passes over a plane.
#[derive(Default)]
struct XScratch {
    /// The rows j of the plane whose lane holds data.
    live: Vec<usize>,
    /// Four lanes interleaved ([`Recursion::run_lanes4`]).
    lanes: Vec<[f64; 4]>,
    /// The y pass's state row.
    row: Vec<f64>,
}

/// `p` mod `n` (one compare for the positions of a line, a division only in a long warm-up).
#[inline(always)]
fn wrap(p: usize, n: usize) -> usize {
    if p < n {
        p
    } else if p < 2 * n {
        p - n
    } else {
        p % n
    }
}

/// s = g x + rho s, element by element (a multiply, a multiply and an add, never fused);
/// with `write`, also x = s.
#[inline]
fn step(isa: Isa, s: &mut [f64], x: &mut [f64], g: f64, rho: f64, write: bool) {
    match isa {
        // SAFETY: the feature was detected on this CPU.
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { step_avx2(s, x, g, rho, write) },
        Isa::Baseline => step_inline(s, x, g, rho, write),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn step_avx2(s: &mut [f64], x: &mut [f64], g: f64, rho: f64, write: bool) {
    step_inline(s, x, g, rho, write)
}

#[inline(always)]
fn step_inline(s: &mut [f64], x: &mut [f64], g: f64, rho: f64, write: bool) {
    let x = &mut x[..s.len()];
    if write {
        for (s, x) in s.iter_mut().zip(x.iter_mut()) {
            *s = g * *x + rho * *s;
            *x = *s;
        }
    } else {
        for (s, x) in s.iter_mut().zip(x.iter()) {
            *s = g * *x + rho * *s;
        }
    }
}

/// One stretch of a periodic axis the recursions run along: `len` cells from `start`
/// (wrapping), the whole axis when `periodic`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Line {
    start: usize,
    len: usize,
    periodic: bool,
}

/// The maximal runs of members of a periodic mask, a run across the end joined to the one at
/// the start; every member makes the one periodic line.
fn lines(mask: &[bool]) -> Vec<Line> {
    let n = mask.len();
    let Some(gap) = mask.iter().position(|&b| !b) else {
        return vec![Line {
            start: 0,
            len: n,
            periodic: true,
        }];
    };
    let mut out = Vec::new();
    let mut t = 1;
    while t <= n {
        let p = (gap + t) % n;
        if mask[p] {
            let start = p;
            let mut len = 0;
            while mask[(start + len) % n] {
                len += 1;
            }
            out.push(Line {
                start,
                len,
                periodic: false,
            });
            t += len;
        } else {
            t += 1;
        }
    }
    out
}

/// Rows of a field, `stride` apart, `width` values each, indexed by position 0..n along the
/// recursion's axis.
struct Rows {
    ptr: *mut f64,
    stride: usize,
    width: usize,
    n: usize,
}

impl Rows {
    /// # Safety
    /// The `n` rows `ptr + p stride .. + width` must be in bounds and used by nothing else while
    /// these rows live.
    unsafe fn new(ptr: *mut f64, stride: usize, width: usize, n: usize) -> Self {
        Rows {
            ptr,
            stride,
            width,
            n,
        }
    }

    /// Row `p`.
    ///
    /// # Safety
    /// No other reference to row `p` may be live.
    #[allow(clippy::mut_from_ref)]
    unsafe fn row(&self, p: usize) -> &mut [f64] {
        debug_assert!(p < self.n);
        // SAFETY: in bounds and exclusive by the contract of `new`.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(p * self.stride), self.width) }
    }
}

/// The field the z pass's tasks share, each writing only its own rows.
struct SharedField(*mut f64, usize);

// SAFETY: every task writes rows no other task touches (one j each).
unsafe impl Sync for SharedField {}

impl SharedField {
    /// The address of value `offset`, after checking that `len` values from it are in bounds.
    fn span(&self, offset: usize, len: usize) -> *mut f64 {
        assert!(offset + len <= self.1, "filter: rows outside the field");
        // SAFETY: in bounds (checked).
        unsafe { self.0.add(offset) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_join_the_run_across_the_end() {
        let mut m = vec![false; 10];
        for i in [8, 9, 0, 1, 4, 5] {
            m[i] = true;
        }
        let l = lines(&m);
        assert_eq!(l.len(), 2);
        assert!(l.contains(&Line {
            start: 8,
            len: 4,
            periodic: false
        }));
        assert!(l.contains(&Line {
            start: 4,
            len: 2,
            periodic: false
        }));
        assert_eq!(
            lines(&[true; 5]),
            vec![Line {
                start: 0,
                len: 5,
                periodic: true
            }]
        );
        assert!(lines(&[false; 5]).is_empty());
    }

    #[test]
    fn the_factorisation_inverts_the_tridiagonal_operator() {
        // T y = x on a periodic line for a line the recursion covers whole and for a wide
        // kernel whose images wrap many times
        for (n, b) in [(40usize, 0.6), (16, 9.0), (7, 0.0)] {
            let rec = Recursion::new(b);
            let x: Vec<f64> = (0..n).map(|i| ((i * 7919 % 13) as f64) - 6.0).collect();
            let mut y = x.clone();
            let rows = unsafe { Rows::new(y.as_mut_ptr(), 1, 1, n) };
            let line = Line {
                start: 3 % n,
                len: n,
                periodic: true,
            };
            rec.run(&rows, line, &mut [0.0], Isa::Baseline);
            for p in 0..n {
                let t = (1.0 + 2.0 * b) * y[p] - b * (y[(p + 1) % n] + y[(p + n - 1) % n]);
                assert!(
                    (t - x[p]).abs() < 1e-12 * (1.0 + b),
                    "n {n} b {b} p {p}: {t} vs {}",
                    x[p]
                );
            }
        }
    }
}
