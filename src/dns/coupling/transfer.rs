//! Trilinear interpolation of staggered (MAC) fields to particle positions, and its exact
//! adjoint, the trilinear extrapolation of particle quantities to the mesh (first step of the
//! two-step projection of section 2.4, Capecelatro & Desjardins 2013).
//!
//! Grid convention (shared with `dns::fluid`): N^3 cells of side dx on a periodic cube,
//! `idx(i,j,k) = i + n (j + n k)`; cell centres at ((i+1/2)dx, (j+1/2)dx, (k+1/2)dx); u on the
//! lower x-face (i dx, (j+1/2)dx, (k+1/2)dx), v and w likewise.
//!
//! Interpolation and extrapolation use the same eight weights, which sum to one, so the mesh sum of
//! an extrapolated quantity equals the particle sum to round-off, and
//! `sum_cells f * extrapolate(q) = q * interpolate(f)` exactly (the adjoint property).

/// Where a field lives on the staggered grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Staggering {
    /// Cell centres (pressure, alpha).
    Cell,
    /// Lower x-faces (u).
    FaceX,
    /// Lower y-faces (v).
    FaceY,
    /// Lower z-faces (w).
    FaceZ,
}

impl Staggering {
    /// The three face staggerings, in component order.
    pub const FACES: [Staggering; 3] = [Staggering::FaceX, Staggering::FaceY, Staggering::FaceZ];

    /// Offset of the storage point of index (0,0,0) from the origin, in units of dx.
    pub fn offset(self) -> [f64; 3] {
        match self {
            Staggering::Cell => [0.5, 0.5, 0.5],
            Staggering::FaceX => [0.0, 0.5, 0.5],
            Staggering::FaceY => [0.5, 0.0, 0.5],
            Staggering::FaceZ => [0.5, 0.5, 0.0],
        }
    }
}

/// The eight mesh indices and trilinear weights of a point on a periodic `n`^3 grid of spacing `dx`.
#[derive(Debug, Clone, Copy)]
pub struct Stencil {
    /// Flat indices `i + n (j + n k)` of the eight surrounding storage points.
    pub idx: [usize; 8],
    /// Their weights (non-negative, sum to one).
    pub w: [f64; 8],
}

impl Stencil {
    /// The stencil of position `x` (m; any real value, wrapped periodically).
    #[inline]
    pub fn new(n: usize, dx: f64, stag: Staggering, x: [f64; 3]) -> Self {
        let o = stag.offset();
        let ax: [Axis; 3] = std::array::from_fn(|d| Axis::new(x[d] / dx - o[d], n));
        Stencil::from_axes(n, ax[0], ax[1], ax[2])
    }

    /// The stencil made of three one-dimensional stencils (x, y, z); corner `c` takes the upper
    /// point along x if bit 0 of `c` is set, along y for bit 1, along z for bit 2.
    #[inline]
    pub fn from_axes(n: usize, ax: Axis, ay: Axis, az: Axis) -> Self {
        let mut idx = [0usize; 8];
        let mut w = [0.0f64; 8];
        for c in 0..8 {
            let (a, b, e) = (c & 1, (c >> 1) & 1, (c >> 2) & 1);
            idx[c] = ax.i[a] + n * (ay.i[b] + n * az.i[e]);
            w[c] = ax.w[a] * ay.w[b] * az.w[e];
        }
        Stencil { idx, w }
    }

    /// The interpolated value of `field` at the stencil's point.
    #[inline]
    pub fn interpolate(&self, field: &[f64]) -> f64 {
        let mut s = 0.0;
        for c in 0..8 {
            s += self.w[c] * field[self.idx[c]];
        }
        s
    }

    /// Adds `q` to `field`, distributed with the trilinear weights (the adjoint of `interpolate`).
    #[inline]
    pub fn extrapolate(&self, field: &mut [f64], q: f64) {
        for c in 0..8 {
            field[self.idx[c]] += self.w[c] * q;
        }
    }
}

/// One-dimensional linear-interpolation stencil on a periodic line of `n` points: the two point
/// indices and their weights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axis {
    /// Lower and upper point index (0..n).
    pub i: [usize; 2],
    /// Their weights (1 - f, f).
    pub w: [f64; 2],
}

impl Axis {
    /// The stencil of `s`, the position in units of the spacing measured from storage point 0
    /// (any real value; wrapped periodically). A NaN `s` gives NaN weights (the caller's
    /// non-finite check reports it).
    #[inline]
    pub fn new(s: f64, n: usize) -> Self {
        // floor without the libm call: truncate, then step down for negative non-integers
        let t = s as i64;
        let i0 = if (t as f64) > s { t - 1 } else { t };
        let f = s - i0 as f64;
        let ni = n as i64;
        let lo = if (0..ni).contains(&i0) {
            i0 as usize
        } else {
            i0.rem_euclid(ni) as usize
        };
        let hi = if lo + 1 == n { 0 } else { lo + 1 };
        Axis {
            i: [lo, hi],
            w: [1.0 - f, f],
        }
    }
}

/// Trilinear interpolation of `field` (staggered as `stag`) at `x`.
pub fn interpolate(field: &[f64], n: usize, dx: f64, stag: Staggering, x: [f64; 3]) -> f64 {
    Stencil::new(n, dx, stag, x).interpolate(field)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn axis_stencil_matches_floor_and_euclidean_wrap() {
        let n = 7usize;
        let mut seed = 3;
        for _ in 0..2000 {
            let s = (lcg(&mut seed) - 0.5) * 40.0;
            let a = Axis::new(s, n);
            let i0 = s.floor();
            let f = s - i0;
            let lo = (i0 as i64).rem_euclid(n as i64) as usize;
            assert_eq!(a.i, [lo, (lo + 1) % n], "s = {s}");
            assert_relative_eq!(a.w[1], f, epsilon = 1e-12);
            assert_relative_eq!(a.w[0] + a.w[1], 1.0, epsilon = 1e-15);
        }
        // integers land on their own point with weight one
        let a = Axis::new(-7.0, n);
        assert_eq!((a.i[0], a.w[0]), (0, 1.0));
        let a = Axis::new(13.0, n);
        assert_eq!((a.i[0], a.w[0]), (6, 1.0));
    }

    #[test]
    fn reproduces_linear_fields_exactly_inside_the_box() {
        let (n, dx) = (6usize, 0.5);
        for stag in [
            Staggering::Cell,
            Staggering::FaceX,
            Staggering::FaceY,
            Staggering::FaceZ,
        ] {
            let o = stag.offset();
            let mut f = vec![0.0; n * n * n];
            for k in 0..n {
                for j in 0..n {
                    for i in 0..n {
                        let p = [
                            (i as f64 + o[0]) * dx,
                            (j as f64 + o[1]) * dx,
                            (k as f64 + o[2]) * dx,
                        ];
                        f[i + n * (j + n * k)] = 1.0 + 2.0 * p[0] - 0.5 * p[1] + 0.25 * p[2];
                    }
                }
            }
            // Points between storage points (no wrap): exact for a linear field.
            let x = [1.1, 1.37, 1.9];
            let exact = 1.0 + 2.0 * x[0] - 0.5 * x[1] + 0.25 * x[2];
            assert_relative_eq!(interpolate(&f, n, dx, stag, x), exact, max_relative = 1e-13);
        }
    }

    #[test]
    fn is_periodic_and_exact_at_nodes() {
        let (n, dx) = (5usize, 0.2);
        let mut seed = 7;
        let f: Vec<f64> = (0..n * n * n).map(|_| lcg(&mut seed)).collect();
        let l = n as f64 * dx;
        let x = [0.03, 0.77, 0.95];
        let a = interpolate(&f, n, dx, Staggering::FaceY, x);
        let b = interpolate(
            &f,
            n,
            dx,
            Staggering::FaceY,
            [x[0] + l, x[1] - 2.0 * l, x[2] + l],
        );
        assert_relative_eq!(a, b, max_relative = 1e-12);
        // At a storage point the value is the stored one.
        let node = [2.0 * dx, 3.5 * dx, 4.5 * dx];
        assert_relative_eq!(
            interpolate(&f, n, dx, Staggering::FaceX, node),
            f[2 + n * (3 + n * 4)],
            max_relative = 1e-12
        );
    }

    #[test]
    fn extrapolation_is_the_exact_adjoint_and_conserves_the_sum() {
        let (n, dx) = (7usize, 1e-3);
        let l = n as f64 * dx;
        let mut seed = 42;
        let f: Vec<f64> = (0..n * n * n).map(|_| lcg(&mut seed) - 0.5).collect();
        for stag in [Staggering::Cell, Staggering::FaceZ] {
            let mut g = vec![0.0; n * n * n];
            let mut total = 0.0;
            let mut lhs = 0.0;
            for _ in 0..50 {
                let x = [lcg(&mut seed) * l, lcg(&mut seed) * l, lcg(&mut seed) * l];
                let q = lcg(&mut seed) + 0.1;
                let s = Stencil::new(n, dx, stag, x);
                s.extrapolate(&mut g, q);
                total += q;
                lhs += q * s.interpolate(&f);
            }
            let sum: f64 = g.iter().sum();
            assert_relative_eq!(sum, total, max_relative = 1e-14);
            let rhs: f64 = f.iter().zip(&g).map(|(a, b)| a * b).sum();
            assert_relative_eq!(lhs, rhs, max_relative = 1e-12);
        }
    }
}
