//! The fluid data on one face storage point, computed from the fluid state: what the frozen
//! region of a coupled step holds ([`super::region`]), and what a particle's stencil reads on a
//! face outside it. Both paths call these functions, so a face has one value whichever path
//! computes it, and a particle that leaves its region in a step changes nothing but the cost.

use super::force::FacePoint;
use crate::dns::fluid::StressKernel;

/// The mass ratio Lambda = rho_p (1 - alpha) / (rho alpha) on the faces, alpha on a face the
/// mean of its two cells.
#[derive(Debug, Clone, Copy)]
pub struct FaceLambda<'a> {
    /// Mesh points per side.
    pub n: usize,
    /// Cell-centred fluid volume fraction.
    pub alpha: &'a [f64],
    /// Particle material density, kg/m^3.
    pub rho_p: f64,
    /// Fluid density, kg/m^3.
    pub rho: f64,
}

impl FaceLambda<'_> {
    /// Lambda on the lower `d`-face of cell `idx` (the face between `idx` and its lower
    /// neighbour along `d`).
    #[inline]
    pub fn at(&self, d: usize, idx: usize) -> f64 {
        let n = self.n;
        let stride = [1usize, n, n * n][d];
        let coord = crate::dns::fluid::grid::index_coord(n, idx, d);
        let lower = if coord == 0 {
            idx + (n - 1) * stride
        } else {
            idx - stride
        };
        let a = 0.5 * (self.alpha[idx] + self.alpha[lower]);
        // most faces hold no particles: skip the division there (same value, 0)
        if a >= 1.0 {
            0.0
        } else {
            self.rho_p * (1.0 - a) / (self.rho * a)
        }
    }
}

/// Everything a face's [`FacePoint`] is made of: the fluid velocity, Lambda (two-way) and
/// div(tau) (with the resolved-stress force).
#[derive(Debug, Clone, Copy)]
pub struct FaceSource<'a> {
    /// The face velocities u, v, w.
    pub uvw: [&'a [f64]; 3],
    /// Lambda (two-way; None: 0).
    pub lambda: Option<FaceLambda<'a>>,
    /// div(tau) (None: 0, no resolved-stress force).
    pub stress: Option<StressKernel<'a>>,
}

impl FaceSource<'_> {
    /// The data of the lower `d`-face of cell `idx`.
    #[inline]
    pub fn point(&self, d: usize, idx: usize) -> FacePoint {
        FacePoint {
            u: self.uvw[d][idx],
            lambda: self.lambda.map_or(0.0, |l| l.at(d, idx)),
            div_tau: self.stress.map_or(0.0, |s| s.component(idx, d)),
        }
    }
}
