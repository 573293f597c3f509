//! The part of the mesh the particles can reach during one fluid step: the cells within
//! `margin` cells (per axis) of a particle's cell. The frozen face data the particles
//! interpolate (fluid velocity, Lambda, div(tau)) are needed only there: a packed aggregate
//! covers a few thousand of the 2 million cells of a 128^3 mesh, and a particle shed from it
//! only the (2 margin + 1)^3 cells around it, so the per-step work of building them follows
//! the particles rather than the box around them.
//!
//! The margin covers the interpolation stencil (one cell either side of the particle's cell)
//! and the particle's motion during the step. It is chosen per particle from its speed at the
//! step's start ([`margin_for`]): a particle moves at most `particle_cfl` <= 1 cell in a step
//! (section 2.5), so [`MARGIN`] (stencil 1 + motion 1 + 1 to spare for the acceleration within
//! the step) covers every particle; one whose speed would carry it at most half a cell,
//! [`SLOW_MARGIN`] = 2, which still leaves it a whole cell, twice its start speed over the
//! step; held particles, which do not move, the stencil alone. Most particles of a packed or
//! dispersed set are slow (the fluid step is bounded by the fastest), so a shed particle's
//! neighbourhood is 5^3 cells rather than 7^3. Faces outside the region hold NaN, so a read
//! outside it could not go unnoticed: it would stop the run with a non-finite force.
//!
//! The set is one bit per cell, a row of bits per x-row (j, k), so that marking a particle's
//! neighbourhood is (2 margin + 1)^2 word operations and the cells of a plane come out in
//! increasing index order.

/// Cells of margin around a moving particle's cell (stencil 1 + motion 1 + spare 1).
pub const MARGIN: usize = 3;
/// Cells of margin around a particle that moves at most [`SLOW_FRACTION`] of a cell in the
/// step at its start speed (stencil 1 + motion 1, half of it to spare).
pub const SLOW_MARGIN: usize = 2;
/// The motion in one step, in cells at the start speed, up to which [`SLOW_MARGIN`] is used.
pub const SLOW_FRACTION: f64 = 0.5;

/// The margin of one particle: the interpolation stencil alone if it is `held` (it does not
/// move in the step), [`SLOW_MARGIN`] if `speed` dt <= [`SLOW_FRACTION`] dx, else [`MARGIN`].
pub fn margin_for(speed: f64, dt: f64, dx: f64, held: bool) -> usize {
    if held {
        1
    } else if speed * dt <= SLOW_FRACTION * dx {
        SLOW_MARGIN
    } else {
        MARGIN
    }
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

    /// The cells within `margin(i)` cells per axis of the cell of each position `pos[i]`
    /// (periodic box of side n dx).
    pub fn around(n: usize, dx: f64, pos: &[[f64; 3]], margin: impl Fn(usize) -> usize) -> Self {
        let mut r = Region::empty(n);
        let ni = n as i64;
        // each distinct particle cell once, with its largest margin (a packed aggregate has a
        // few particles per cell)
        let mut cells: Vec<([usize; 3], usize)> = pos
            .iter()
            .enumerate()
            .map(|(i, x)| {
                let c =
                    std::array::from_fn(|d| ((x[d] / dx).floor() as i64).rem_euclid(ni) as usize);
                (c, margin(i))
            })
            .collect();
        cells.sort_unstable_by_key(|(c, m)| (c[2], c[1], c[0], std::cmp::Reverse(*m)));
        cells.dedup_by_key(|(c, _)| *c);
        for (c, margin) in &cells {
            let m = (*margin).min(n / 2) as i64;
            let whole = 2 * m + 1 >= ni;
            for dk in -m..=m {
                let k = (c[2] as i64 + dk).rem_euclid(ni) as usize;
                for dj in -m..=m {
                    let j = (c[1] as i64 + dj).rem_euclid(ni) as usize;
                    let row = r.row_mut(j, k);
                    if whole {
                        set_bits(row, 0, n);
                        continue;
                    }
                    // the x-interval c - m ..= c + m, split where it wraps
                    let lo = c[0] as i64 - m;
                    let hi = c[0] as i64 + m + 1;
                    if lo < 0 {
                        set_bits(row, (lo + ni) as usize, n);
                        set_bits(row, 0, hi as usize);
                    } else if hi > ni {
                        set_bits(row, lo as usize, n);
                        set_bits(row, 0, (hi - ni) as usize);
                    } else {
                        set_bits(row, lo as usize, hi as usize);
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

    /// The region is exactly the cells within the margin of a particle's cell (periodic
    /// distance per axis), for particles near a corner of the box, on meshes that are and are
    /// not multiples of 64 and one the margin spans; plane by plane in increasing order, and
    /// the difference of two regions is the cells of one that the other lacks.
    #[test]
    fn region_is_the_margin_around_the_particles_across_the_periodic_boundary() {
        for n in [5usize, 20, 64, 70] {
            let dx = 0.5;
            let l = n as f64 * dx;
            let pos = [[0.1, l - 0.2, 0.3 * l], [0.5 * l, 0.5 * l, 0.5 * l]];
            let r = Region::around(n, dx, &pos, |_| MARGIN);
            let cell = |x: f64| ((x / dx).floor() as i64).rem_euclid(n as i64);
            let dist = |a: i64, b: i64| {
                let d = (a - b).rem_euclid(n as i64);
                d.min(n as i64 - d)
            };
            let near_any = |pos: &[[f64; 3]], i: usize, j: usize, k: usize| {
                pos.iter().any(|x| {
                    dist(i as i64, cell(x[0])) <= MARGIN as i64
                        && dist(j as i64, cell(x[1])) <= MARGIN as i64
                        && dist(k as i64, cell(x[2])) <= MARGIN as i64
                })
            };
            let mut want = Vec::new();
            for k in 0..n {
                for j in 0..n {
                    for i in 0..n {
                        let near = near_any(&pos, i, j, k);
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
            if n > 2 * MARGIN + 1 {
                assert!(
                    want.len() < n * n * n,
                    "n {n}: the region is not everything"
                );
            }
            // the cells of the first particle's region that the second one's lacks
            let a = Region::around(n, dx, &pos[..1], |_| MARGIN);
            let b = Region::around(n, dx, &pos[1..], |_| MARGIN);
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

    /// Per-particle margins: each particle marks its own neighbourhood, two particles in one
    /// cell the larger; the margin follows the speed and the hold.
    #[test]
    fn each_particle_marks_its_own_margin() {
        let (n, dx) = (20usize, 1.0);
        let pos = [[2.5, 2.5, 2.5], [2.7, 2.2, 2.9], [12.5, 12.5, 12.5]];
        let margins = [1usize, 3, 1];
        let r = Region::around(n, dx, &pos, |i| margins[i]);
        let want = Region::around(n, dx, &pos[..1], |_| 3).cell_count()
            + Region::around(n, dx, &pos[2..], |_| 1).cell_count();
        assert_eq!(r.cell_count(), want);
        assert_eq!(want, 7 * 7 * 7 + 27);
        assert!(r.contains_cell(5, 5, 5) && !r.contains_cell(14, 12, 12));
        assert!(r.contains_cell(13, 11, 13));
        assert_eq!(margin_for(0.0, 1.0, 1.0, true), 1);
        assert_eq!(margin_for(0.5, 1.0, 1.0, false), SLOW_MARGIN);
        assert_eq!(margin_for(0.51, 1.0, 1.0, false), MARGIN);
    }
}
