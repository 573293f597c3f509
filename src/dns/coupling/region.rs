//! The part of the mesh the particles reach during one fluid step, where the frozen face data
//! they interpolate (fluid velocity, Lambda, div(tau)) are built ahead: a packed aggregate
//! covers a few thousand of the 2 million cells of a 128^3 mesh, and a particle shed from it a
//! few dozen cells, so the per-step work of building them follows the particles rather than the
//! box around them.
//!
//! The region is a cache, not a bound: a stencil point outside it is computed from the fluid
//! state when read, by the same functions ([`super::faces`]), so where the region ends changes
//! the cost, never a value. Each particle marks, per axis, the cells of every interpolation
//! stencil (one cell either side of the cell holding the point) over the positions within
//! `reach` cells of its own ([`reach_for`]: twice the distance its start speed carries it in
//! the step; held particles, which do not move, only their stencil). Most particles of a
//! packed or dispersed set move a few per cent of a cell in a step (the fluid step is bounded
//! by the fastest), so a free particle marks 3^3 or 3^2 x 4 cells, up to 7^3 at the speed bound
//! (one cell per step, reach 2); a particle that goes further than its reach reads its missing faces from the fluid.
//!
//! A step that reads each particle's faces once (the fluid sampled at the step's start, or
//! held particles) builds the region only while it holds few cells per particle, as around a
//! packed aggregate; for a dispersed set every face is read from the fluid state instead
//! (`CouplingParams::region_max_cells_per_particle`).
//!
//! The set is one bit per cell, a row of bits per x-row (j, k), so that marking a particle's
//! neighbourhood is a few word operations per row and the cells of a plane come out in
//! increasing index order.

/// The default reach, in multiples of the distance a particle's start speed carries it in the
/// step (`CouplingParams::region_reach_factor`).
pub const REACH_FACTOR: f64 = 2.0;

/// The reach of one particle, in cells: 0 if it is `held` (it does not move in the step), else
/// `factor` `speed` dt / dx.
pub fn reach_for(speed: f64, dt: f64, dx: f64, held: bool, factor: f64) -> f64 {
    if held { 0.0 } else { factor * speed * dt / dx }
}

/// A set of cells of the n^3 mesh.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Region {
    n: usize,
    /// 64-bit words per x-row.
    words: usize,
    /// Membership bits, row (j, k) at words (j + n k) words ..; bit i % 64 of word i / 64.
    bits: Vec<u64>,
}

impl Region {
    /// The empty region of an `n`^3 mesh.
    pub fn empty(n: usize) -> Self {
        let words = n.div_ceil(64);
        Region {
            n,
            words,
            bits: vec![0; words * n * n],
        }
    }

    /// The cells of every interpolation stencil within `reach(i)` cells of each position
    /// `pos[i]`: per axis, from the cell below that of s - reach to the cell above that of
    /// s + reach, s = x / dx (periodic box of side n dx).
    pub fn around(n: usize, dx: f64, pos: &[[f64; 3]], reach: impl Fn(usize) -> f64) -> Self {
        let mut r = Region::empty(n);
        let ni = n as i64;
        // each distinct box once (a packed aggregate has a few particles per cell, most of
        // them marking the same cells)
        let mut boxes: Vec<[[i64; 2]; 3]> = pos
            .iter()
            .enumerate()
            .map(|(i, x)| {
                let q = reach(i).clamp(0.0, ni as f64);
                std::array::from_fn(|d| {
                    let s = x[d] / dx;
                    let lo = (s - q).floor() as i64 - 1;
                    let hi = (s + q).floor() as i64 + 1;
                    // the lower end in 0..n, the upper end relative to it
                    let w = lo.rem_euclid(ni);
                    [w, w + (hi - lo)]
                })
            })
            .collect();
        boxes.sort_unstable_by_key(|b| [b[2], b[1], b[0]]);
        boxes.dedup();
        for b in &boxes {
            for k in wrapped(b[2], n)
                .into_iter()
                .flatten()
                .flat_map(|(a, e)| a..e)
            {
                for j in wrapped(b[1], n)
                    .into_iter()
                    .flatten()
                    .flat_map(|(a, e)| a..e)
                {
                    let row = r.row_mut(j, k);
                    for (a, e) in wrapped(b[0], n).into_iter().flatten() {
                        set_bits(row, a, e);
                    }
                }
            }
        }
        r
    }

    fn row(&self, j: usize, k: usize) -> &[u64] {
        let o = (j + self.n * k) * self.words;
        &self.bits[o..o + self.words]
    }

    fn row_mut(&mut self, j: usize, k: usize) -> &mut [u64] {
        let o = (j + self.n * k) * self.words;
        &mut self.bits[o..o + self.words]
    }

    /// Whether the cell (i, j, k) is a member.
    pub fn contains_cell(&self, i: usize, j: usize, k: usize) -> bool {
        self.row(j, k)[i / 64] >> (i % 64) & 1 == 1
    }

    /// Number of cells in the region.
    pub fn cell_count(&self) -> usize {
        self.bits.iter().map(|w| w.count_ones() as usize).sum()
    }

    /// The cell indices i + n (j + n k) of the region in z-plane `k`, increasing.
    pub fn plane_cells(&self, k: usize) -> impl Iterator<Item = usize> + '_ {
        self.plane_cells_without(k, None)
    }

    /// The cells of [`Self::plane_cells`] that are not in `other` (all with `None`).
    pub fn plane_cells_without<'a>(
        &'a self,
        k: usize,
        other: Option<&'a Region>,
    ) -> impl Iterator<Item = usize> + 'a {
        let (n, words) = (self.n, self.words);
        (0..n).flat_map(move |j| {
            let here = self.row(j, k);
            let there = other.map(|o| o.row(j, k));
            (0..words).flat_map(move |w| {
                let bits = here[w] & !there.map_or(0, |t| t[w]);
                let base = n * (j + n * k) + 64 * w;
                BitIter(bits).map(move |b| base + b)
            })
        })
    }

    /// All cell indices of the region, increasing.
    pub fn cells(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.n).flat_map(move |k| self.plane_cells(k))
    }
}

/// The cells `a..=b` of a periodic axis of `n` cells (`a` in 0..n, `b >= a`) as at most two
/// half-open intervals in 0..n: all of it when the span covers the axis.
fn wrapped([a, b]: [i64; 2], n: usize) -> [Option<(usize, usize)>; 2] {
    let ni = n as i64;
    if b - a + 1 >= ni {
        [Some((0, n)), None]
    } else if b >= ni {
        [Some((a as usize, n)), Some((0, (b - ni + 1) as usize))]
    } else {
        [Some((a as usize, b as usize + 1)), None]
    }
}

/// Sets bits a..b of a row.
fn set_bits(row: &mut [u64], a: usize, b: usize) {
    let mut i = a;
    while i < b {
        let (w, o) = (i / 64, i % 64);
        let len = (b - i).min(64 - o);
        let mask = if len == 64 {
            u64::MAX
        } else {
            ((1u64 << len) - 1) << o
        };
        row[w] |= mask;
        i += len;
    }
}

/// The positions of the set bits of a word, increasing.
struct BitIter(u64);

impl Iterator for BitIter {
    type Item = usize;

    #[inline]
    fn next(&mut self) -> Option<usize> {
        if self.0 == 0 {
            return None;
        }
        let b = self.0.trailing_zeros() as usize;
        self.0 &= self.0 - 1;
        Some(b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Whether cell `c` lies in the periodic interval of cells `lo..=hi` of an axis of `n`.
    fn in_span(c: i64, lo: i64, hi: i64, n: i64) -> bool {
        hi - lo + 1 >= n || (c - lo).rem_euclid(n) <= hi - lo
    }

    /// The region is exactly the cells, per axis, from the cell below that of s - reach to the
    /// cell above that of s + reach of some particle (periodic), for particles near a corner of
    /// the box and reaches of none, a fraction of a cell and several cells, on meshes that are
    /// and are not multiples of 64 and one a box spans; plane by plane in increasing order, and
    /// the difference of two regions is the cells of one that the other lacks.
    #[test]
    fn region_is_the_stencils_within_reach_across_the_periodic_boundary() {
        for n in [5usize, 20, 64, 70] {
            let dx = 0.5;
            let l = n as f64 * dx;
            let pos = [
                [0.1, l - 0.2, 0.3 * l],
                [0.5 * l, 0.5 * l, 0.5 * l],
                [0.76 * l, 0.02, l - 0.01],
            ];
            let reach = [0.0, 0.3, 2.6];
            let r = Region::around(n, dx, &pos, |i| reach[i]);
            let ni = n as i64;
            let near_any = |i: usize, j: usize, k: usize| {
                pos.iter().zip(reach).any(|(x, q)| {
                    [i, j, k].iter().zip(x).all(|(&c, &xd)| {
                        let s = xd / dx;
                        let lo = (s - q).floor() as i64 - 1;
                        let hi = (s + q).floor() as i64 + 1;
                        in_span(c as i64, lo, hi, ni)
                    })
                })
            };
            let mut want = Vec::new();
            for k in 0..n {
                for j in 0..n {
                    for i in 0..n {
                        let near = near_any(i, j, k);
                        assert_eq!(r.contains_cell(i, j, k), near, "n {n}: ({i},{j},{k})");
                        if near {
                            want.push(i + n * (j + n * k));
                        }
                    }
                }
            }
            let cells: Vec<usize> = r.cells().collect();
            assert_eq!(cells, want, "n {n}: the cells in increasing order");
            assert_eq!(r.cell_count(), want.len());
            assert!((0..n).all(|k| r.plane_cells(k).all(|c| c / (n * n) == k)));
            if n >= 20 {
                assert!(
                    want.len() < n * n * n,
                    "n {n}: the region is not everything"
                );
            }
            // the cells of the first particle's region that the second one's lacks
            let a = Region::around(n, dx, &pos[..1], |_| 0.0);
            let b = Region::around(n, dx, &pos[1..2], |_| 0.3);
            let diff: Vec<usize> = (0..n)
                .flat_map(|k| a.plane_cells_without(k, Some(&b)))
                .collect();
            let want_diff: Vec<usize> = a
                .cells()
                .filter(|&c| !b.contains_cell(c % n, (c / n) % n, c / (n * n)))
                .collect();
            assert_eq!(diff, want_diff, "n {n}");
        }
    }

    /// Per-particle reaches: a particle at rest marks the 3^3 cells of its stencils, one whose
    /// reach crosses a cell face one more layer there, two particles of one cell the union;
    /// the reach follows the speed and the hold.
    #[test]
    fn each_particle_marks_its_own_reach() {
        let (n, dx) = (20usize, 1.0);
        let pos = [[2.5, 2.5, 2.5], [2.7, 2.2, 2.9], [12.5, 12.5, 12.5]];
        let alone = |x: [f64; 3], q: f64| Region::around(n, dx, &[x], |_| q).cell_count();
        assert_eq!(alone(pos[0], 0.0), 27);
        assert_eq!(alone(pos[0], 0.4), 27, "within its own cell");
        assert_eq!(
            alone(pos[0], 0.6),
            5 * 5 * 5,
            "both faces crossed on every axis"
        );
        assert_eq!(
            alone(pos[1], 0.25),
            3 * 4 * 4,
            "y crosses the lower face, z the upper"
        );
        let reach = [0.0, 0.25, 0.0];
        let r = Region::around(n, dx, &pos, |i| reach[i]);
        // the first particle's box lies in the second's; the third is far from both
        assert_eq!(r.cell_count(), 3 * 4 * 4 + 27);
        assert!(r.contains_cell(3, 0, 4) && !r.contains_cell(4, 2, 2));
        assert!(r.contains_cell(13, 11, 13) && !r.contains_cell(14, 12, 12));
        assert_eq!(reach_for(3.0, 1.0, 1.0, true, REACH_FACTOR), 0.0);
        assert_eq!(reach_for(0.25, 1.0, 2.0, false, 3.0), 0.375);
    }
}
