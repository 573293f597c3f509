//! The pair force: soft-sphere normal contact (2.8)-(2.10), Coulomb friction (2.11), the torque
//! of (2.6), and the van der Waals attraction of the selected cohesion law (2.13)-(2.16).
//!
//! Choices, where the paper leaves room:
//! * The linear spring-dashpot force is used as written in (2.8), with no clipping of the
//!   (slightly attractive) dashpot force at the end of a collision: the contact then lasts exactly
//!   tau_col of (2.10) and restitutes exactly e for a binary collision.
//! * (2.11) is kinetic Coulomb friction: magnitude mu_f |f_n^col| opposite the tangential slip
//!   velocity of the contact point, rotation included, v_t = (v_i - v_j)_t + (a_i w_i + a_j w_j) x n.
//!   Below the slip speed `slip_regularization` it is scaled linearly to zero so that a
//!   sticking contact does not chatter. The friction magnitude uses the collision force only
//!   (spring plus dashpot), not the cohesion: DMT additivity as in the paper.
//! * The damping is computed from the contact part only (never from the cohesive force: LAMMPS
//!   issue 4180).
//! * Torque arms are the distances from the centres to the contact point,
//!   a_i = r_ij r_i / (r_i + r_j), which equal d_p/2 of (2.6) up to half the overlap and make the
//!   pair conserve angular momentum exactly.
//! * The damping coefficient of (2.9) is written for a general pair with the reduced mass
//!   m_i m_j / (m_i + m_j) (= m_p/2 for the paper's equal particles).

use super::cohesion::{CohesionModel, NormalContact};
use super::particles::{cross, dot};

/// Everything the pair kernel needs, resolved once from [`super::DemParams`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairLaw {
    /// Spring stiffness k, N/m.
    pub stiffness: f64,
    /// zeta / sqrt(k m_pair) from (2.9): -2 ln e / sqrt(pi^2 + ln^2 e).
    pub damping_factor: f64,
    /// zeta of (2.9) when every particle has the same mass (m_pair = m_p/2), else negative.
    pub mono_damping: f64,
    /// Friction coefficient mu_f.
    pub friction: f64,
    /// Slip regularisation speed, m/s.
    pub slip_regularization: f64,
    /// The solved cohesion law.
    pub cohesion: CohesionModel,
    /// Precomputed pair constants for equal spheres (None for polydisperse sets).
    pub mono: Option<MonoPair>,
}

impl PairLaw {
    /// Fills [`PairLaw::mono`] for equal spheres of diameter `d`.
    pub fn with_mono(mut self, d: Option<f64>) -> Self {
        self.mono = d.map(|d| {
            let cut = d + self.range_gap(d);
            MonoPair {
                sum_r: d,
                inv_sum_r: 1.0 / d,
                d_eq: d,
                cut2: cut * cut,
            }
        });
        self
    }
}

/// Pair constants precomputed when every particle has the same diameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MonoPair {
    /// r_i + r_j = d_p, m.
    pub sum_r: f64,
    /// 1 / (r_i + r_j).
    pub inv_sum_r: f64,
    /// The equal-size diameter d_p, m.
    pub d_eq: f64,
    /// Square of the interaction range d_p + gap, m^2.
    pub cut2: f64,
}

/// The force and torque of one pair: `[f_i (3), g (3)]`, where f_i is the force on the first
/// particle (the second feels -f_i) and the torques are r_i g and r_j g.
pub type PairOutput = [f64; 6];

/// The constants of one pair: sizes, interaction range, reduced mass and damping (2.9).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairGeometry {
    /// r_i + r_j, m.
    pub sum_r: f64,
    /// 1 / (r_i + r_j).
    pub inv_sum_r: f64,
    /// Equal-size diameter 4 r_i r_j / (r_i + r_j), m.
    pub d_eq: f64,
    /// Square of the interaction range r_i + r_j + gap, m^2.
    pub cut2: f64,
    /// r_i, m.
    pub radius_i: f64,
    /// r_j, m.
    pub radius_j: f64,
    /// m_i m_j / (m_i + m_j), kg.
    pub reduced_mass: f64,
    /// zeta of (2.9) for the spring k, kg/s.
    pub zeta: f64,
}

/// The state of one particle that the pair kernel reads.
#[derive(Clone, Copy, Debug)]
pub struct Side {
    /// Velocity.
    pub vel: [f64; 3],
    /// Angular velocity.
    pub omega: [f64; 3],
    /// Radius.
    pub radius: f64,
    /// Mass.
    pub mass: f64,
}

impl PairLaw {
    /// The largest surface gap at which a pair of equal-size diameter `d_eq` interacts.
    #[inline(always)]
    pub fn range_gap(&self, d_eq: f64) -> f64 {
        self.cohesion.range_gap(d_eq)
    }

    /// The gap as a fraction of d_eq (for the neighbour list).
    pub fn range_gap_fraction(&self, d_ref: f64) -> f64 {
        self.range_gap(d_ref) / d_ref
    }

    /// The per-pair constants of spheres `a` and `b` (the reference path for any sizes and
    /// masses; the solver precomputes them once for equal spheres, [`PairLaw::mono_geometry`]).
    #[inline(always)]
    pub fn geometry(&self, radius_i: f64, radius_j: f64, mass_i: f64, mass_j: f64) -> PairGeometry {
        let (sum_r, inv_sum_r, d_eq, cut2) = match self.mono {
            Some(m) => (m.sum_r, m.inv_sum_r, m.d_eq, m.cut2),
            None => {
                let sum_r = radius_i + radius_j;
                let d_eq = 4.0 * radius_i * radius_j / sum_r;
                let cut = sum_r + self.range_gap(d_eq);
                (sum_r, 1.0 / sum_r, d_eq, cut * cut)
            }
        };
        let zeta = if self.mono_damping >= 0.0 {
            self.mono_damping
        } else {
            self.damping_factor * (self.stiffness * mass_i * mass_j / (mass_i + mass_j)).sqrt()
        };
        PairGeometry {
            sum_r,
            inv_sum_r,
            d_eq,
            cut2,
            radius_i,
            radius_j,
            reduced_mass: mass_i * mass_j / (mass_i + mass_j),
            zeta,
        }
    }

    /// The pair constants shared by every pair when all particles are equal spheres of
    /// diameter `d` and mass `m` (None unless the law was made for equal spheres and equal masses).
    pub fn mono_geometry(&self, d: f64, m: f64) -> Option<PairGeometry> {
        (self.mono.is_some() && self.mono_damping >= 0.0)
            .then(|| self.geometry(0.5 * d, 0.5 * d, m, m))
    }

    /// The pair force for separation `dx = x_j - x_i`. `bonded` is the pair's contact history
    /// (JKR only: a JKR contact persists until the necking gap, and forms at touch).
    /// The reference form; the solver calls [`PairLaw::kernel`] with hoisted constants, which
    /// gives bit for bit the same result.
    #[inline(always)]
    pub fn pair_force(&self, dx: [f64; 3], a: &Side, b: &Side, bonded: &mut bool) -> PairOutput {
        let g = self.geometry(a.radius, b.radius, a.mass, b.mass);
        self.kernel(dx, a.vel, b.vel, a.omega, b.omega, &g, bonded)
    }

    /// The pair kernel: the force for separation `dx = x_j - x_i` between particles of
    /// velocities `vi`, `vj` and angular velocities `wi`, `wj`, with the pair constants `g`.
    /// A pair beyond the interaction range costs one squared-distance test.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn kernel(
        &self,
        dx: [f64; 3],
        vi: [f64; 3],
        vj: [f64; 3],
        wi: [f64; 3],
        wj: [f64; 3],
        g: &PairGeometry,
        bonded: &mut bool,
    ) -> PairOutput {
        let r2 = dot(dx, dx);
        if r2 >= g.cut2 || r2 == 0.0 {
            *bonded = false;
            return [0.0; 6];
        }
        let r = r2.sqrt();
        let inv_r = 1.0 / r;
        let n = [dx[0] * inv_r, dx[1] * inv_r, dx[2] * inv_r];
        let s = r - g.sum_r;
        let vrel = [vi[0] - vj[0], vi[1] - vj[1], vi[2] - vj[2]];
        let vn = dot(vrel, n);
        // Normal force along +n on i (attraction positive), the load that sets the friction
        // limit, and whether the contact carries friction.
        let contact = NormalContact {
            stiffness: self.stiffness,
            zeta: g.zeta,
            damping_factor: self.damping_factor,
            reduced_mass: g.reduced_mass,
            d_eq: g.d_eq,
        };
        let Some(normal) = self.cohesion.normal(s, vn, &contact, bonded) else {
            return [0.0; 6];
        };
        let (fnorm, load, in_contact) = (normal.force, normal.load, normal.in_contact);
        let mut out = [0.0; 6];
        if in_contact {
            let fr = r * g.inv_sum_r;
            let (ai, aj) = (fr * g.radius_i, fr * g.radius_j);
            let w = [
                ai * wi[0] + aj * wj[0],
                ai * wi[1] + aj * wj[1],
                ai * wi[2] + aj * wj[2],
            ];
            let wxn = cross(w, n);
            let vt = [
                vrel[0] - vn * n[0] + wxn[0],
                vrel[1] - vn * n[1] + wxn[1],
                vrel[2] - vn * n[2] + wxn[2],
            ];
            let vt_mag = dot(vt, vt).sqrt();
            let denom = vt_mag.max(self.slip_regularization);
            if denom > 0.0 {
                let c = -self.friction * load.abs() / denom;
                let ft = [c * vt[0], c * vt[1], c * vt[2]];
                let gt = cross(n, ft);
                out = [ft[0], ft[1], ft[2], gt[0] * fr, gt[1] * fr, gt[2] * fr];
            }
        }
        out[0] += fnorm * n[0];
        out[1] += fnorm * n[1];
        out[2] += fnorm * n[2];
        out
    }
}
