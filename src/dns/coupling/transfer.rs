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
        let mut base = [0usize; 3];
        let mut next = [0usize; 3];
        let mut f = [0.0f64; 3];
        let nf = n as f64;
        for d in 0..3 {
            let mut s = (x[d] / dx - o[d]).rem_euclid(nf);
            if s >= nf {
                s = 0.0; // rem_euclid can round up to n for tiny negative inputs
            }
            let i0 = s.floor();
            f[d] = s - i0;
            let i0 = (i0 as usize).min(n - 1);
            base[d] = i0;
            next[d] = if i0 + 1 == n { 0 } else { i0 + 1 };
        }
        let mut idx = [0usize; 8];
        let mut w = [0.0f64; 8];
        for c in 0..8 {
            let (a, b, e) = (c & 1, (c >> 1) & 1, (c >> 2) & 1);
            let i = if a == 0 { base[0] } else { next[0] };
            let j = if b == 0 { base[1] } else { next[1] };
            let k = if e == 0 { base[2] } else { next[2] };
            idx[c] = i + n * (j + n * k);
            let wx = if a == 0 { 1.0 - f[0] } else { f[0] };
            let wy = if b == 0 { 1.0 - f[1] } else { f[1] };
            let wz = if e == 0 { 1.0 - f[2] } else { f[2] };
            w[c] = wx * wy * wz;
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
