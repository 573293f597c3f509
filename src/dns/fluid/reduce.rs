//! Deterministic sums over the grid: each plane is summed in four lanes (so that the
//! additions do not wait on one another), and the plane sums are added in plane order, so a
//! sum does not depend on the number of threads, and a fused pass that sums a plane while it is
//! in cache gets the same bits as a separate pass over the field.

use rayon::prelude::*;

/// Sum of one plane (or any slice) in four lanes.
#[inline(always)]
pub(crate) fn lane_sum(x: &[f64]) -> f64 {
    let mut l = [0.0; 4];
    let mut it = x.chunks_exact(4);
    for c in &mut it {
        for t in 0..4 {
            l[t] += c[t];
        }
    }
    (l[0] + l[1]) + (l[2] + l[3]) + it.remainder().iter().fold(0.0, |s, v| s + v)
}

/// Sums of x, of y and of x*y over one plane, in lanes as [`lane_sum`].
#[inline(always)]
pub(crate) fn lane_sums3(x: &[f64], y: &[f64]) -> [f64; 3] {
    sums3::<false>(x, y).0
}

/// [`lane_sums3`] of `x` and `y` (the same bits), and whether every `x` is 0, in one pass.
#[inline(always)]
pub(crate) fn lane_sums3_and_zero(x: &[f64], y: &[f64]) -> ([f64; 3], bool) {
    sums3::<true>(x, y)
}

/// The lanes of [`lane_sums3`], with the zero test of `x` when `ZERO` (else it stays true).
#[inline(always)]
fn sums3<const ZERO: bool>(x: &[f64], y: &[f64]) -> ([f64; 3], bool) {
    let mut l = [[0.0; 4]; 3];
    let mut zero = true;
    let mut ix = x.chunks_exact(4);
    let mut iy = y.chunks_exact(4);
    for (c, e) in (&mut ix).zip(&mut iy) {
        for t in 0..4 {
            l[0][t] += c[t];
            l[1][t] += e[t];
            l[2][t] += c[t] * e[t];
            if ZERO {
                zero &= c[t] == 0.0;
            }
        }
    }
    let mut s = l.map(|l| (l[0] + l[1]) + (l[2] + l[3]));
    for (p, q) in ix.remainder().iter().zip(iy.remainder()) {
        s[0] += p;
        s[1] += q;
        s[2] += p * q;
        if ZERO {
            zero &= *p == 0.0;
        }
    }
    (s, zero)
}

/// Adds per-plane values in plane order.
pub(crate) fn in_plane_order<const K: usize>(per: &[[f64; K]]) -> [f64; K] {
    per.iter().fold([0.0; K], |mut t, s| {
        for (t, s) in t.iter_mut().zip(s) {
            *t += s;
        }
        t
    })
}

/// Sum of `a` over the grid (planes of `pl` values).
pub(crate) fn grid_sum(a: &[f64], pl: usize) -> f64 {
    let v: Vec<[f64; 1]> = a.par_chunks(pl).map(|x| [lane_sum(x)]).collect();
    in_plane_order(&v)[0]
}

/// Sums of a, of b and of a*b over the grid.
pub(crate) fn grid_sums3(a: &[f64], b: &[f64], pl: usize) -> [f64; 3] {
    let v: Vec<[f64; 3]> = a
        .par_chunks(pl)
        .zip(b.par_chunks(pl))
        .map(|(x, y)| lane_sums3(x, y))
        .collect();
    in_plane_order(&v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fused_sums_and_zero_flag_equal_the_separate_passes() {
        let y: Vec<f64> = (0..103).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut x: Vec<f64> = (0..103).map(|i| (i as f64 * 0.11).cos() * 1e-3).collect();
        assert_eq!(lane_sums3_and_zero(&x, &y), (lane_sums3(&x, &y), false));
        x.iter_mut().for_each(|v| *v = 0.0);
        assert_eq!(lane_sums3_and_zero(&x, &y), (lane_sums3(&x, &y), true));
        // a single non-zero value, in the lanes or in the remainder
        for at in [0, 50, 102] {
            let mut z = x.clone();
            z[at] = 1e-30;
            assert!(!lane_sums3_and_zero(&z, &y).1, "at {at}");
        }
    }
}
