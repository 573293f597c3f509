//! The filtering kernel G of (2.17)-(2.18): the second step of the two-step projection.
//!
//! The paper (after Capecelatro & Desjardins 2013) diffuses the trilinearly extrapolated field
//! implicitly with a second-order ADI scheme so that the result resembles a Gaussian of
//! characteristic size delta_f. Two kernels of that diffusion are offered ([`FilterKernel`]), both
//! with the mesh's own second-order Laplacian, applied per axis with the gains
//!
//! ```text
//! implicit_diffusion (default): 1 / (1 + (sigma^2 / 2) kt_d^2)      one backward-Euler step (NGA2)
//! gaussian:                     exp(-(sigma^2 / 2) kt_d^2)           the exact solution
//! kt_d^2 = (2/dx^2)(1 - cos(k_d dx))
//! ```
//!
//! i.e. diffusion to "time" sigma^2/2 with unit diffusivity (the same coefficient NGA2 uses,
//! `0.5 (delta_f / (2 sqrt(2 ln 2)))^2`), in one implicit step or exactly. The Gaussian kernel is
//! the lattice Gaussian: its kernel is positive
//! (exp of the discrete Laplacian, which has non-negative off-diagonal entries), its k = 0 gain is
//! exactly 1 so the mesh sum is preserved to round-off, and its variance per direction is exactly
//! sigma^2 on any mesh (even when sigma < dx), which the tests measure; the implicit step's
//! variance is sigma^2 too and its kernel positive, with exponential tails.
//!
//! Width convention: delta_f is the full width at half maximum (FWHM), as in NGA2, so
//! `sigma = delta_f / (2 sqrt(2 ln 2)) = delta_f / 2.3548`.
//!
//! Either kernel is separable. Its 1-D factor h_j (the inverse DFT of the per-axis gain on the
//! periodic lattice) decays like a Gaussian or exponentially; the filter's reach is where
//! |h_j| falls below 1e-15 h_0. The implicit step's factor is applied as the two first-order
//! recursions its tridiagonal operator factorises into (`filter/recursive.rs`: two multiplies
//! and an add per value and pass, whatever the width). The Gaussian's is truncated at the
//! reach, renormalised to sum to one (changing its variance by far less than 1e-12 relative),
//! and applied as three direct periodic convolutions along x, y and z, as follows. Lanes, rows
//! and planes that are exactly zero stay zero, and within a row only the x-runs the data reach
//! are touched, so the cost follows the region the particles occupy, not the mesh. Each output
//! value is a fixed-order sum (x: over the inputs in increasing position; y: over the input rows
//! in increasing j; z: over the taps in order), whatever the threads, the vector width (a
//! multiply and an add, never fused) or the loop blocking: parallel with rayon and independent
//! of the thread count.

mod recursive;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// How a kernel's 1-D factor is applied along an axis.
#[derive(Debug, Clone, Copy, PartialEq)]
enum LineOp {
    /// Direct convolution with the truncated taps (the Gaussian, which has no short recursion).
    Taps,
    /// The implicit step's exact factorisation into two first-order recursions.
    Recursive(recursive::Recursion),
}

impl LineOp {
    /// The recursions of the implicit step for the diffusion number `b` = (sigma^2/2)/dx^2.
    fn recursive(b: f64) -> Self {
        LineOp::Recursive(recursive::Recursion::new(b))
    }
}

/// The shape of the filter kernel. Both have the variance sigma^2 per direction of a Gaussian
/// whose FWHM is delta_f; they differ in their tails.
///
/// The paper says only that the diffused projection "resembles a Gaussian" and is computed
/// implicitly by approximate factorisation (ADI). NGA2, the open successor of the paper's code,
/// takes one backward-Euler step of the whole diffusion "time" sigma^2/2,
/// (1 - (sigma^2/2) d^2/dx^2)(1 - (sigma^2/2) d^2/dy^2)(1 - (sigma^2/2) d^2/dz^2) A* = A, whose
/// per-axis gain 1/(1 + (sigma^2/2) kt^2) has exponential (Laplace-like) tails rather than
/// Gaussian ones: more of the momentum exchange and of the solid volume reaches the cells
/// around a dense aggregate. Which scheme the paper's ADI was is not stated, so it is a case
/// parameter (`coupling.filter_kernel`). The coupled run's default is the implicit step: it is
/// the implicit, factorised diffusion the paper describes (an exact Gaussian is not what an
/// implicit solve gives), and at Ad = 3 its load yields the packed aggregate about twice as
/// late as the Gaussian's (VALIDATION, "Ad = 3: which load makes the packing yield").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FilterKernel {
    /// The exact lattice Gaussian (diffusion to time sigma^2/2 solved exactly).
    Gaussian,
    /// One backward-Euler step of the same diffusion by approximate factorisation (NGA2), the
    /// coupled run's default.
    #[default]
    ImplicitDiffusion,
}

impl FilterKernel {
    /// Gain of one axis at the modified wavenumber squared `kt2` (1/m^2) for `sigma` (m).
    fn gain(self, sigma: f64, kt2: f64) -> f64 {
        let a = sigma * sigma / 2.0;
        match self {
            FilterKernel::Gaussian => (-a * kt2).exp(),
            FilterKernel::ImplicitDiffusion => 1.0 / (1.0 + a * kt2),
        }
    }
}

/// The Gaussian standard deviation of a kernel whose full width at half maximum is `fwhm`.
pub fn sigma_from_fwhm(fwhm: f64) -> f64 {
    fwhm / (2.0 * (2.0 * std::f64::consts::LN_2).sqrt())
}

/// The filter G of (2.17)-(2.18) on a periodic `n`^3 grid, either kernel (see the module docs;
/// named for the Gaussian both resemble).
#[derive(Debug, Clone)]
pub struct GaussianFilter {
    n: usize,
    sigma: f64,
    /// How the 1-D factor is applied along each axis.
    line: LineOp,
    /// Kernel taps h_{-r..=r} (index r is the centre); their half-width is the filter's reach.
    taps: Vec<f64>,
    /// The field between the y and z passes.
    scratch: Vec<f64>,
    /// Which rows of `scratch` the y pass wrote, per plane.
    live: Vec<bool>,
    /// Which x-lanes held data for the x pass, per plane.
    lanes: Vec<bool>,
    isa: Isa,
}

impl GaussianFilter {
    /// A filter of full width at half maximum `fwhm` (m) on an `n`^3 grid of spacing `dx` (m).
    pub fn new(n: usize, dx: f64, fwhm: f64) -> Self {
        Self::with_kernel(n, dx, fwhm, FilterKernel::Gaussian)
    }

    /// A filter of the given kernel shape whose variance per direction is that of a Gaussian of
    /// full width at half maximum `fwhm` (m), on an `n`^3 grid of spacing `dx` (m).
    pub fn with_kernel(n: usize, dx: f64, fwhm: f64, kernel: FilterKernel) -> Self {
        let sigma = sigma_from_fwhm(fwhm);
        let gain: Vec<f64> = (0..n)
            .map(|m| {
                let kdx = 2.0 * std::f64::consts::PI * m as f64 / n as f64;
                let kt2 = 2.0 * (1.0 - kdx.cos()) / (dx * dx);
                kernel.gain(sigma, kt2)
            })
            .collect();
        // h_j = (1/n) sum_m g_m cos(2 pi m j / n) (g is real and even)
        let h: Vec<f64> = (0..n)
            .map(|j| {
                gain.iter()
                    .enumerate()
                    .map(|(m, g)| {
                        g * (2.0 * std::f64::consts::PI * (m * j % n) as f64 / n as f64).cos()
                    })
                    .sum::<f64>()
                    / n as f64
            })
            .collect();
        let h0 = h[0];
        let mut r = 0;
        while r < n / 2 && h[r + 1].abs() >= 1e-15 * h0 {
            r += 1;
        }
        // taps for offsets -r..=r; when the kernel wraps around the whole lane, keep one period
        let mut taps: Vec<f64> = (0..=2 * r)
            .map(|t| {
                let off = t as i64 - r as i64;
                h[off.rem_euclid(n as i64) as usize]
            })
            .collect();
        if 2 * r + 1 > n {
            taps.truncate(n);
        }
        let sum: f64 = taps.iter().sum();
        taps.iter_mut().for_each(|t| *t /= sum);
        let line = match kernel {
            FilterKernel::Gaussian => LineOp::Taps,
            FilterKernel::ImplicitDiffusion => LineOp::recursive(sigma * sigma / 2.0 / (dx * dx)),
        };
        GaussianFilter {
            n,
            sigma,
            line,
            taps,
            scratch: Vec::new(),
            live: Vec::new(),
            lanes: Vec::new(),
            isa: Isa::detect(),
        }
    }

    /// The Gaussian standard deviation sigma (m).
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// Kernel half-width in cells.
    pub fn radius(&self) -> usize {
        self.taps.len() / 2
    }

    /// Filters `field` (an `n`^3 array in `i + n (j + n k)` order) in place.
    pub fn apply(&mut self, field: &mut [f64]) {
        let all = AxisMasks::full(self.n);
        self.apply_within(field, &all);
    }

    /// The axis masks of the filtered support of data inside `m`: each coordinate within the
    /// kernel's reach of a member.
    pub fn reach(&self, m: &AxisMasks) -> AxisMasks {
        let n = self.n as i64;
        let r = (self.taps.len() / 2) as i64;
        let t = self.taps.len() as i64;
        AxisMasks {
            m: std::array::from_fn(|d| {
                (0..n)
                    .map(|i| (0..t).any(|o| m.m[d][(i - (o - r)).rem_euclid(n) as usize]))
                    .collect()
            }),
        }
    }

    /// [`GaussianFilter::apply`] for a field that is zero outside the box `m` (per-axis
    /// masks): only the rows and planes the data and the kernel reach are touched, and the
    /// result is zero outside [`GaussianFilter::reach`] of `m`. With the Gaussian's taps every
    /// output value is the same sum over the same taps in the same order as the whole-field
    /// pass (up to the sign of zero), so the box only saves work; the implicit step's recursions
    /// start at the reach's ends and differ from the whole-field pass by less than 1e-15 of the
    /// data (what the taps' truncation leaves out too).
    pub fn apply_within(&mut self, field: &mut [f64], m: &AxisMasks) {
        if let LineOp::Recursive(rec) = self.line {
            assert_eq!(
                field.len(),
                self.n.pow(3),
                "filter: field of the wrong size"
            );
            let reach = self.reach(m);
            rec.apply_within(field, m, &reach, self.isa);
            return;
        }
        let n = self.n;
        assert_eq!(field.len(), n * n * n, "filter: field of the wrong size");
        let reach = self.reach(m);
        let taps = &self.taps;
        let r = taps.len() / 2;
        let [mx, my, mz] = &m.m;
        let input_runs = runs_of(mx);
        let (ry, rz) = (&reach.m[1], &reach.m[2]);
        let box_rows: Vec<usize> = (0..n).filter(|&j| my[j]).collect();
        let reach_rows: Vec<usize> = (0..n).filter(|&j| ry[j]).collect();
        // after the x pass every row holds data only in the x-runs of the reach: the y and z
        // passes work on those runs (the same sums per element, none of the zeros beside)
        let runs = runs_of(&reach.m[0]);
        let isa = self.isa;
        // x: along contiguous lanes (only the lanes of the box can hold data); `lanes` marks
        // those that hold any, the y pass's input rows
        let (mut tmp, mut live, mut lanes) = (
            std::mem::take(&mut self.scratch),
            std::mem::take(&mut self.live),
            std::mem::take(&mut self.lanes),
        );
        lanes.clear();
        lanes.resize(n * n, false);
        field
            .par_chunks_mut(n * n)
            .zip(lanes.par_chunks_mut(n))
            .enumerate()
            .filter(|(k, _)| mz[*k])
            .for_each_init(
                || vec![0.0; n],
                |buf, (_, (plane, lanes))| {
                    for &j in &box_rows {
                        let lane = &mut plane[n * j..n * (j + 1)];
                        if runs_are_zero(lane, &input_runs) {
                            continue;
                        }
                        lanes[j] = true;
                        for &(a, b) in &input_runs {
                            buf[a..b].copy_from_slice(&lane[a..b]);
                            lane[a..b].fill(0.0);
                        }
                        scatter_lane(lane, buf, &input_runs, taps, r);
                    }
                },
            );
        // y: each z-plane of the box into the scratch plane, rows of the reach only; `live`
        // marks the scratch rows that received anything (the z pass reads no other)
        tmp.resize(n * n * n, 0.0);
        live.clear();
        live.resize(n * n, false);
        tmp.par_chunks_mut(n * n)
            .zip(live.par_chunks_mut(n))
            .zip(field.par_chunks(n * n).zip(lanes.par_chunks(n)))
            .enumerate()
            .filter(|(k, _)| mz[*k])
            .for_each_init(Vec::new, |srcs, (_, ((out, live), (plane, full)))| {
                for &jo in &reach_rows {
                    // output row jo sums its input rows in increasing j, as the scatter
                    // from each input row in turn did
                    srcs.clear();
                    srcs.extend(
                        (0..taps.len())
                            .map(|t| (wrap(jo + n + r - t, n), taps[t]))
                            .filter(|&(j, _)| full[j]),
                    );
                    if srcs.is_empty() {
                        continue;
                    }
                    srcs.sort_unstable_by_key(|&(j, _)| j);
                    live[jo] = true;
                    let o = &mut out[n * jo..n * (jo + 1)];
                    for &(a, b) in &runs {
                        gather(isa, &mut o[a..b], srcs, |j| &plane[n * j + a..n * j + b]);
                    }
                }
            });
        // z: each output row (j, k) of the reach gathers the scratch rows (j, k - (t - r)) in
        // tap order (the same sums as plane by plane). Tiles of a few j, all their planes, per
        // task: a tile's column of scratch rows stays in cache while its planes are filtered.
        let planes: Vec<usize> = (0..n).filter(|&k| rz[k]).collect();
        let out = DisjointRows(field.as_mut_ptr(), field.len());
        reach_rows
            .par_chunks(Z_TILE_ROWS)
            .for_each_init(Vec::new, |srcs, tile| {
                for &k in &planes {
                    for &j in tile {
                        srcs.clear();
                        srcs.extend(
                            (0..taps.len())
                                .map(|t| (wrap(k + n + r - t, n), taps[t]))
                                .filter(|&(ks, _)| mz[ks] && live[n * ks + j]),
                        );
                        // SAFETY: row (j, k) belongs to this tile only, and nothing else touches
                        // `field` during this pass.
                        let o = unsafe { out.row(n * (j + n * k), n) };
                        for &(a, b) in &runs {
                            gather(isa, &mut o[a..b], srcs, |ks| {
                                &tmp[n * (j + n * ks) + a..n * (j + n * ks) + b]
                            });
                        }
                    }
                }
            });
        self.scratch = tmp;
        self.live = live;
        self.lanes = lanes;
    }
}

/// Rows of the z pass per task: 4 rows of all 128 planes of a 128^3 mesh are 512 KB of scratch.
const Z_TILE_ROWS: usize = 4;

/// A field whose rows tasks write concurrently, each row by one task only.
struct DisjointRows(*mut f64, usize);

// SAFETY: every use hands out rows that no other task touches (see `row`).
unsafe impl Sync for DisjointRows {}

impl DisjointRows {
    /// The `len` values from `offset`.
    ///
    /// # Safety
    /// No other reference to these values may exist while the returned one lives.
    #[allow(clippy::mut_from_ref)]
    unsafe fn row(&self, offset: usize, len: usize) -> &mut [f64] {
        assert!(offset + len <= self.1, "filter: row outside the field");
        // SAFETY: in bounds (checked), exclusive by the caller's guarantee.
        unsafe { std::slice::from_raw_parts_mut(self.0.add(offset), len) }
    }
}

/// `x` mod `n` for 0 <= x < 3 n (two compares rather than a division in the hot loops).
#[inline(always)]
fn wrap(mut x: usize, n: usize) -> usize {
    if x >= n {
        x -= n;
    }
    if x >= n {
        x -= n;
    }
    debug_assert!(x < n);
    x
}

/// Whether the runs `runs` of `lane` hold only zeros (either sign): eight values at a time
/// without an early exit inside a block, so the test vectorises (most lanes of a dilute
/// deposit are zero, and a value-by-value scan of each showed in the dispersed state's
/// profile).
fn runs_are_zero(lane: &[f64], runs: &[(usize, usize)]) -> bool {
    runs.iter().all(|&(a, b)| {
        let x = &lane[a..b];
        let mut blocks = x.chunks_exact(8);
        let clear = blocks
            .by_ref()
            .all(|c| c.iter().fold(true, |z, &v| z & (v == 0.0)));
        clear && blocks.remainder().iter().all(|&v| v == 0.0)
    })
}

/// The maximal runs [a, b) of members of `mask`.
fn runs_of(mask: &[bool]) -> Vec<(usize, usize)> {
    let mut runs = Vec::new();
    let mut i = 0;
    while i < mask.len() {
        if mask[i] {
            let a = i;
            while i < mask.len() && mask[i] {
                i += 1;
            }
            runs.push((a, i));
        } else {
            i += 1;
        }
    }
    runs
}

/// o = sum over `srcs` (in their order) of h times the row `row(index)`: for each element the
/// sum ((0 + h_1 x_1) + h_2 x_2) + ..., a multiply and an add each, never fused, so every
/// instruction set gives the same bits. Empty `srcs` gives zeros. Four sources per sweep over
/// `o` (the same order per element, a quarter of the loads and stores of `o`).
#[inline]
fn gather<'a>(isa: Isa, o: &mut [f64], srcs: &[(usize, f64)], row: impl Fn(usize) -> &'a [f64]) {
    o.fill(0.0);
    let mut quads = srcs.chunks_exact(4);
    for q in &mut quads {
        let x = [row(q[0].0), row(q[1].0), row(q[2].0), row(q[3].0)];
        let h = [q[0].1, q[1].1, q[2].1, q[3].1];
        match isa {
            // SAFETY: the feature was detected on this CPU.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { axpy4_avx2(o, h, x) },
            Isa::Baseline => axpy4_inline(o, h, x),
        }
    }
    for &(idx, h) in quads.remainder() {
        let x = row(idx);
        match isa {
            // SAFETY: as above.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { axpy_avx2(o, h, x) },
            Isa::Baseline => axpy_inline(o, h, x),
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn axpy4_avx2(o: &mut [f64], h: [f64; 4], x: [&[f64]; 4]) {
    axpy4_inline(o, h, x)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn axpy_avx2(o: &mut [f64], h: f64, x: &[f64]) {
    axpy_inline(o, h, x)
}

#[inline(always)]
fn axpy4_inline(o: &mut [f64], h: [f64; 4], x: [&[f64]; 4]) {
    let len = o.len();
    let (x0, x1, x2, x3) = (&x[0][..len], &x[1][..len], &x[2][..len], &x[3][..len]);
    for e in 0..len {
        o[e] = (((o[e] + h[0] * x0[e]) + h[1] * x1[e]) + h[2] * x2[e]) + h[3] * x3[e];
    }
}

#[inline(always)]
fn axpy_inline(o: &mut [f64], h: f64, x: &[f64]) {
    let x = &x[..o.len()];
    for (o, x) in o.iter_mut().zip(x) {
        *o += h * x;
    }
}

/// The widest vector instructions the row updates may use on this CPU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Isa {
    Baseline,
    #[cfg(target_arch = "x86_64")]
    Avx2,
}

impl Isa {
    fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            return Isa::Avx2;
        }
        Isa::Baseline
    }
}

/// Adds the taps times each non-zero value of `src` within `runs` (increasing, disjoint) into
/// the periodic `lane`, value by value in increasing position (the order every output element
/// sums in).
fn scatter_lane(lane: &mut [f64], src: &[f64], runs: &[(usize, usize)], taps: &[f64], r: usize) {
    let n = lane.len();
    let len = taps.len();
    for m in runs.iter().flat_map(|&(a, b)| a..b) {
        let x = src[m];
        if x == 0.0 {
            continue;
        }
        if m >= r && m - r + len <= n {
            for (o, h) in lane[m - r..m - r + len].iter_mut().zip(taps) {
                *o += h * x;
            }
        } else {
            for (t, h) in taps.iter().enumerate() {
                lane[wrap(m + n + t - r, n)] += h * x;
            }
        }
    }
}

/// A box of the periodic n^3 mesh as one coordinate mask per axis (the cells whose i, j and k
/// are all members). The support of deposited particle data is such a box, and so is its
/// filtered support.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisMasks {
    /// Membership of each coordinate, per axis x, y, z.
    pub m: [Vec<bool>; 3],
}

impl AxisMasks {
    /// The whole mesh.
    pub fn full(n: usize) -> Self {
        AxisMasks {
            m: std::array::from_fn(|_| vec![true; n]),
        }
    }

    /// Nothing.
    pub fn empty(n: usize) -> Self {
        AxisMasks {
            m: std::array::from_fn(|_| vec![false; n]),
        }
    }

    /// Members of either box, per axis (a box containing both).
    pub fn union(&self, o: &AxisMasks) -> AxisMasks {
        AxisMasks {
            m: std::array::from_fn(|d| {
                self.m[d]
                    .iter()
                    .zip(&o.m[d])
                    .map(|(a, b)| *a || *b)
                    .collect()
            }),
        }
    }

    /// Calls `f(offset, len)` for every run of the box's consecutive x members in every x-row
    /// (j, k) of its y and z members: the flat offset of the run's first cell and its length.
    pub fn for_each_run(&self, mut f: impl FnMut(usize, usize)) {
        let n = self.m[0].len();
        let runs = runs_of(&self.m[0]);
        for k in (0..n).filter(|&k| self.m[2][k]) {
            for j in (0..n).filter(|&j| self.m[1][j]) {
                for &(a, b) in &runs {
                    f(n * (j + n * k) + a, b - a);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Measured variance along each axis of the filtered unit impulse at cell (c, c, c).
    fn impulse_moments(n: usize, dx: f64, fwhm: f64) -> (Vec<f64>, [f64; 3], f64) {
        let c = n / 2;
        let mut f = vec![0.0; n * n * n];
        f[c + n * (c + n * c)] = 1.0;
        let mut filt = GaussianFilter::new(n, dx, fwhm);
        filt.apply(&mut f);
        let mut var = [0.0; 3];
        let mut sum = 0.0;
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let v = f[i + n * (j + n * k)];
                    sum += v;
                    let d = [
                        (i as f64 - c as f64) * dx,
                        (j as f64 - c as f64) * dx,
                        (k as f64 - c as f64) * dx,
                    ];
                    for a in 0..3 {
                        var[a] += v * d[a] * d[a];
                    }
                }
            }
        }
        (f, var, sum)
    }

    #[test]
    fn zero_runs_are_found_whatever_the_block_and_the_sign() {
        let mut lane = vec![0.0; 29];
        lane[3] = -0.0;
        let runs = [(0, 5), (7, 29)];
        assert!(runs_are_zero(&lane, &runs));
        for (i, v) in [(4, 1e-300), (12, -2.0), (28, 3.0), (20, f64::NAN)] {
            let mut l = lane.clone();
            l[i] = v;
            assert!(!runs_are_zero(&l, &runs), "{i} {v}");
        }
        // outside the runs nothing is read
        lane[6] = 1.0;
        assert!(runs_are_zero(&lane, &runs));
        assert!(runs_are_zero(&lane, &[]));
    }

    #[test]
    fn kernel_width_is_delta_f_as_fwhm_and_mass_is_kept() {
        // 128^3 paper mesh: dx = 62.5 um, delta_f = 8 d_p = 160 um (2.56 dx).
        let (n, dx, fwhm) = (32usize, 62.5e-6, 160e-6);
        let (f, var, sum) = impulse_moments(n, dx, fwhm);
        let sigma = sigma_from_fwhm(fwhm);
        assert_relative_eq!(sum, 1.0, max_relative = 1e-13);
        for v in var {
            assert_relative_eq!(v.sqrt(), sigma, max_relative = 1e-6);
        }
        assert!(f.iter().all(|&x| x > -1e-15), "kernel must be non-negative");
    }

    #[test]
    fn resolved_kernel_has_half_maximum_at_delta_f_over_two() {
        // With delta_f = 10 dx the lattice Gaussian is close to the continuous one: the measured
        // half maximum of the profile through the centre lies within 2 % of delta_f / 2.
        let (n, dx) = (48usize, 1.0);
        let fwhm = 10.0 * dx;
        let (f, _, _) = impulse_moments(n, dx, fwhm);
        let c = n / 2;
        let peak = f[c + n * (c + n * c)];
        let prof: Vec<f64> = (0..n).map(|i| f[i + n * (c + n * c)] / peak).collect();
        let mut r_half = 0.0;
        for i in c..n - 1 {
            if prof[i] >= 0.5 && prof[i + 1] < 0.5 {
                // interpolate ln(profile), exact for a Gaussian's parabola at this resolution
                let (a, b) = (prof[i].ln(), prof[i + 1].ln());
                let t = (0.5f64.ln() - a) / (b - a);
                r_half = (i - c) as f64 * dx + t * dx;
            }
        }
        assert_relative_eq!(r_half, fwhm / 2.0, max_relative = 0.02);
    }

    #[test]
    fn subgrid_width_is_still_exact_in_variance() {
        // 32^3 paper mesh: dx = 250 um > sigma = 68 um.
        let (n, dx, fwhm) = (16usize, 250e-6, 160e-6);
        let (f, var, sum) = impulse_moments(n, dx, fwhm);
        assert_relative_eq!(sum, 1.0, max_relative = 1e-13);
        for v in var {
            assert_relative_eq!(v.sqrt(), sigma_from_fwhm(fwhm), max_relative = 1e-9);
        }
        assert!(f.iter().all(|&x| x > -1e-15));
    }

    #[test]
    fn implicit_diffusion_kernel_is_one_backward_euler_step() {
        // (1 - a Dxx)(1 - a Dyy)(1 - a Dzz) applied to the filtered impulse gives the impulse
        // back (a = sigma^2/2, D the mesh's 3-point second difference); the variance per axis is
        // still sigma^2 and the kernel is positive with heavier tails than the Gaussian's.
        let (n, dx, fwhm) = (32usize, 62.5e-6, 160e-6);
        let c = n / 2;
        let id = |i: usize, j: usize, k: usize| i + n * (j + n * k);
        let mut f = vec![0.0; n * n * n];
        f[id(c, c, c)] = 1.0;
        let mut filt = GaussianFilter::with_kernel(n, dx, fwhm, FilterKernel::ImplicitDiffusion);
        filt.apply(&mut f);
        let sigma = sigma_from_fwhm(fwhm);
        let a = sigma * sigma / 2.0 / (dx * dx);
        let mut g = f.clone();
        for axis in 0..3 {
            let src = g.clone();
            for k in 0..n {
                for j in 0..n {
                    for i in 0..n {
                        let mut p = [i, j, k];
                        let here = src[id(i, j, k)];
                        p[axis] = (p[axis] + 1) % n;
                        let up = src[id(p[0], p[1], p[2])];
                        p[axis] = (p[axis] + n - 2) % n;
                        let down = src[id(p[0], p[1], p[2])];
                        g[id(i, j, k)] = here - a * (up - 2.0 * here + down);
                    }
                }
            }
        }
        for (m, &v) in g.iter().enumerate() {
            let want = if m == id(c, c, c) { 1.0 } else { 0.0 };
            assert!((v - want).abs() < 1e-12, "cell {m}: {v}");
        }
        let mut var = 0.0;
        for i in 0..n {
            let s: f64 = (0..n * n).map(|jk| f[i + n * jk]).sum();
            var += s * ((i as f64 - c as f64) * dx).powi(2);
        }
        // the exponential tails wrap around the 32-cell box: 1e-7 of the variance
        assert_relative_eq!(var.sqrt(), sigma, max_relative = 1e-6);
        assert!(f.iter().all(|&x| x > -1e-15));
        let (gauss, _, _) = impulse_moments(n, dx, fwhm);
        for off in [4, 6] {
            let (a, b) = (f[id(c + off, c, c)], gauss[id(c + off, c, c)]);
            assert!(a > 3.0 * b, "exponential tails at {off} cells: {a} vs {b}");
        }
    }

    /// The documented fixed-order sums, written out naively: x, per output, over the inputs in
    /// increasing position; y over the input rows in increasing j; z over the taps in order.
    fn reference(filt: &GaussianFilter, f: &[f64]) -> Vec<f64> {
        let n = filt.n;
        let (taps, r) = (&filt.taps, filt.taps.len() / 2);
        let tap = |out: usize, inp: usize| {
            let t = (out + r + n - inp) % n;
            (t < taps.len()).then(|| taps[t])
        };
        let id = |c: [usize; 3]| c[0] + n * (c[1] + n * c[2]);
        // along `axis`, each output sums the inputs in increasing position
        let increasing = |src: &[f64], axis: usize| {
            let mut out = vec![0.0; n * n * n];
            for k in 0..n {
                for j in 0..n {
                    for i in 0..n {
                        let mut c = [i, j, k];
                        let o = c[axis];
                        let mut acc = 0.0;
                        for m in 0..n {
                            c[axis] = m;
                            if let Some(h) = tap(o, m) {
                                acc += h * src[id(c)];
                            }
                        }
                        out[id([i, j, k])] = acc;
                    }
                }
            }
            out
        };
        let b = increasing(&increasing(f, 0), 1);
        let mut a = vec![0.0; n * n * n];
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let mut acc = 0.0;
                    for (t, h) in taps.iter().enumerate() {
                        let ks = (k + n + r - t) % n;
                        acc += h * b[id([i, j, ks])];
                    }
                    a[id([i, j, k])] = acc;
                }
            }
        }
        a
    }

    /// The optimised passes (x-runs, row skipping, register blocks, z tiles, wide vectors) sum
    /// exactly what the reference sums in the same order: equal values, for a box that wraps
    /// around the periodic boundary on a mesh the kernel nearly spans and on one it wraps.
    #[test]
    fn box_passes_give_the_fixed_order_sums() {
        for (n, fwhm) in [(24usize, 3.0), (12, 3.0), (20, 1.2)] {
            let mut filt = GaussianFilter::new(n, 1.0, fwhm);
            let (m, members) = wrapping_mask(n);
            let mut f = vec![0.0; n * n * n];
            let mut seed = 0.61f64;
            for (q, &i) in members[0].iter().enumerate() {
                for (w, &j) in members[1].iter().enumerate() {
                    for &k in members[2].iter().skip((q + w) % 3) {
                        seed = (seed * 7919.3 + 0.113).fract();
                        f[i + n * (j + n * k)] = seed - 0.3;
                    }
                }
            }
            let want = reference(&filt, &f);
            filt.apply_within(&mut f, &m);
            for (c, (a, b)) in f.iter().zip(&want).enumerate() {
                assert!(a == b, "n {n}: cell {c}: {a:e} vs {b:e}");
            }
            // a second call reuses the scratch of the first
            let mut g = vec![0.0; n * n * n];
            g[1 + n * (3 + n * 2)] = 1.0;
            let want = reference(&filt, &g);
            filt.apply_within(&mut g, &m);
            assert!(
                g.iter().zip(&want).all(|(a, b)| a == b),
                "n {n}: second call"
            );
        }
    }

    /// A box that wraps around the periodic boundary on every axis, and its members per axis.
    fn wrapping_mask(n: usize) -> (AxisMasks, [Vec<usize>; 3]) {
        let mut m = AxisMasks::empty(n);
        let members = [
            vec![n - 2, n - 1, 0, 1, 5, 6],
            vec![3, 4, 5, 8, n - 1],
            vec![0, 2, 3, 4, n / 2],
        ];
        for (mask, cells) in m.m.iter_mut().zip(&members) {
            for &c in cells {
                mask[c] = true;
            }
        }
        (m, members)
    }

    /// Data in every cell of [`wrapping_mask`]'s box.
    fn wrapping_box(n: usize) -> (AxisMasks, Vec<f64>) {
        let (m, members) = wrapping_mask(n);
        let mut f = vec![0.0; n * n * n];
        let mut seed = 0.37f64;
        for &i in &members[0] {
            for &j in &members[1] {
                for &k in &members[2] {
                    seed = (seed * 7919.3 + 0.113).fract();
                    f[i + n * (j + n * k)] = seed - 0.3;
                }
            }
        }
        (m, f)
    }

    /// The implicit step's recursions give its kernel's convolution (the truncated taps, summed
    /// naively) to 1e-14 of the data, zero outside the reach, on meshes the kernel nearly spans,
    /// wraps (n = 12) and on the paper's 128^3 width.
    #[test]
    fn implicit_step_recursions_equal_its_convolution() {
        for (n, dx, fwhm) in [
            (24usize, 1.0, 3.0),
            (12, 1.0, 3.0),
            (20, 1.0, 1.2),
            (40, 62.5e-6, 160e-6),
        ] {
            let mut filt =
                GaussianFilter::with_kernel(n, dx, fwhm, FilterKernel::ImplicitDiffusion);
            assert!(matches!(filt.line, LineOp::Recursive(_)));
            let (m, mut f) = wrapping_box(n);
            let scale = f.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            let want = reference(&filt, &f);
            let reach = filt.reach(&m);
            filt.apply_within(&mut f, &m);
            let (mut sum, mut sum_want) = (0.0, 0.0);
            for k in 0..n {
                for j in 0..n {
                    for i in 0..n {
                        let c = i + n * (j + n * k);
                        let inside = reach.m[0][i] && reach.m[1][j] && reach.m[2][k];
                        if !inside {
                            assert_eq!(f[c], 0.0, "n {n}: cell {c} outside the reach");
                        }
                        assert!(
                            (f[c] - want[c]).abs() < 1e-14 * scale,
                            "n {n}: cell {c}: {:e} vs {:e}",
                            f[c],
                            want[c]
                        );
                        sum += f[c];
                        sum_want += want[c];
                    }
                }
            }
            assert!(
                (sum - sum_want).abs() < 1e-13 * scale,
                "n {n}: mesh sum {sum} vs {sum_want}"
            );
            // the whole-field pass of the same data agrees with the box's
            let (_, mut g) = wrapping_box(n);
            filt.apply(&mut g);
            assert!(g.iter().zip(&f).all(|(a, b)| (a - b).abs() < 1e-15 * scale));
        }
    }

    /// Both kernels give the same bits on one thread and on three.
    #[test]
    fn filter_bits_do_not_depend_on_the_thread_count() {
        for kernel in [FilterKernel::Gaussian, FilterKernel::ImplicitDiffusion] {
            let run = |threads: usize| {
                let (m, mut f) = wrapping_box(24);
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| {
                    GaussianFilter::with_kernel(24, 1.0, 3.0, kernel).apply_within(&mut f, &m)
                });
                f
            };
            let (a, b) = (run(1), run(3));
            assert!(
                a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()),
                "{kernel:?}"
            );
        }
    }

    #[test]
    fn filter_is_linear_and_treats_axes_alike() {
        let n = 8usize;
        let mut a = vec![0.0; n * n * n];
        a[1 + n * (2 + n * 3)] = 1.0;
        let mut b = vec![0.0; n * n * n];
        b[3 + n * (1 + n * 2)] = 1.0; // cyclic permutation of the axes
        let mut filt = GaussianFilter::new(n, 1.0, 2.0);
        filt.apply(&mut a);
        filt.apply(&mut b);
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    // a(i,j,k) relative to (1,2,3) equals b(k,i,j) relative to (3,1,2)
                    let va = a[i + n * (j + n * k)];
                    let vb = b[k + n * (i + n * j)];
                    assert!((va - vb).abs() < 1e-15);
                }
            }
        }
    }
}
