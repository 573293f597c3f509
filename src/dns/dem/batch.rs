//! The pair kernel for equal spheres, over blocks of pairs in structure-of-arrays form.
//!
//! The same law as [`PairLaw::pair_force`] ((2.8)-(2.11), (2.13)-(2.14), the torque of (2.6)),
//! with the same floating-point operations in the same order, so every pair's result is bit
//! for bit the reference's. What differs is the shape of the work: a block of [`BLOCK`] pairs
//! is gathered into lane arrays, and the arithmetic runs over the lanes with no branch (every
//! "if" is a select), so the compiler vectorises it and the square roots and divisions of
//! different pairs overlap instead of forming one long dependency chain per pair. Lanes
//! outside the interaction range are computed on a safe stand-in distance and masked to zero.
//!
//! The attraction is the law's own [`CohesionLaw::force`] (written with selects), the lane loop
//! monomorphised for each law through [`LawVisitor`]: a law is written once, for both kernels.
//! Used for the run types that dominate the cost: equal spheres of equal mass with a law whose
//! [`CohesionLaw::BATCHED`] holds (none, Hamaker (2.13), Gu et al. (2.14)). JKR (contact history
//! and an iterative contact radius) and polydisperse sets use the scalar reference kernel.

use super::cohesion::{CohesionLaw, CohesionModel, LawVisitor};
use super::contact::{PairGeometry, PairLaw, PairOutput};

/// Pairs per block.
pub const BLOCK: usize = 64;

/// The constants of the equal-sphere kernel, resolved from a [`PairLaw`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MonoKernel {
    geometry: PairGeometry,
    stiffness: f64,
    friction: f64,
    slip_regularization: f64,
    cohesion: CohesionModel,
    isa: Isa,
}

/// The instruction set the lane loop is compiled for, detected once. Only the vector width
/// changes: the operations (add, multiply, divide, square root, compare, select; never a
/// fused multiply-add) are IEEE-exact in every one, so the results are the same bits.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Isa {
    Baseline,
    #[cfg(target_arch = "x86_64")]
    Avx2,
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

impl Isa {
    fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx512f") {
                return Isa::Avx512;
            }
            if std::is_x86_feature_detected!("avx2") {
                return Isa::Avx2;
            }
        }
        Isa::Baseline
    }
}

/// One block of pairs as lane arrays: separation x_j - x_i, the two velocities and angular
/// velocities.
#[derive(Clone, Debug)]
pub struct PairBlock {
    dx: [[f64; BLOCK]; 3],
    vrel: [[f64; BLOCK]; 3],
    wi: [[f64; BLOCK]; 3],
    wj: [[f64; BLOCK]; 3],
    /// The block's results, `out[c][lane]` with c as in [`PairOutput`].
    pub out: [[f64; BLOCK]; 6],
}

impl Default for PairBlock {
    fn default() -> Self {
        PairBlock {
            dx: [[0.0; BLOCK]; 3],
            vrel: [[0.0; BLOCK]; 3],
            wi: [[0.0; BLOCK]; 3],
            wj: [[0.0; BLOCK]; 3],
            out: [[0.0; BLOCK]; 6],
        }
    }
}

impl PairBlock {
    /// Sets lane `l` to the pair with separation `dx` and the particles' velocities and
    /// angular velocities.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // several lane arrays in lockstep
    pub fn set(
        &mut self,
        l: usize,
        dx: [f64; 3],
        vi: [f64; 3],
        vj: [f64; 3],
        wi: [f64; 3],
        wj: [f64; 3],
    ) {
        for c in 0..3 {
            self.dx[c][l] = dx[c];
            self.vrel[c][l] = vi[c] - vj[c];
            self.wi[c][l] = wi[c];
            self.wj[c][l] = wj[c];
        }
    }

    /// Marks lanes `from..BLOCK` empty (beyond the interaction range: their output is zero).
    pub fn clear_from(&mut self, from: usize) {
        for row in &mut self.dx {
            for v in &mut row[from..] {
                *v = 0.0;
            }
        }
    }

    /// The result of lane `l`.
    #[inline(always)]
    pub fn output(&self, l: usize) -> PairOutput {
        [
            self.out[0][l],
            self.out[1][l],
            self.out[2][l],
            self.out[3][l],
            self.out[4][l],
            self.out[5][l],
        ]
    }
}

impl MonoKernel {
    /// The batched kernel for `law` when every particle is a sphere of diameter `d` and mass
    /// `m`; None where the scalar kernel must be used (JKR, or a law not made for equal spheres).
    pub fn new(law: &PairLaw, d: f64, m: f64) -> Option<Self> {
        let geometry = law.mono_geometry(d, m)?;
        if !law.cohesion.batched() {
            return None;
        }
        Some(MonoKernel {
            geometry,
            stiffness: law.stiffness,
            friction: law.friction,
            slip_regularization: law.slip_regularization,
            cohesion: law.cohesion,
            isa: Isa::detect(),
        })
    }

    /// The same kernel restricted to the baseline instruction set (for tests).
    pub fn baseline(mut self) -> Self {
        self.isa = Isa::Baseline;
        self
    }

    /// Computes `block.out` for all its lanes.
    pub fn compute(&self, block: &mut PairBlock) {
        match self.isa {
            Isa::Baseline => self.compute_inline(block),
            // SAFETY: the features were detected on this CPU.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { self.compute_avx2(block) },
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => unsafe { self.compute_avx512(block) },
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn compute_avx2(&self, block: &mut PairBlock) {
        self.compute_inline(block)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    fn compute_avx512(&self, block: &mut PairBlock) {
        self.compute_inline(block)
    }

    #[inline(always)]
    fn compute_inline(&self, block: &mut PairBlock) {
        /// The lane loop with the concrete law.
        struct Lanes<'a> {
            kernel: &'a MonoKernel,
            block: &'a mut PairBlock,
        }
        impl LawVisitor for Lanes<'_> {
            type Output = ();
            #[inline(always)]
            fn visit<L: CohesionLaw>(self, law: &L) {
                let (d, law) = (self.kernel.geometry.d_eq, *law);
                self.kernel.lanes(self.block, move |s| law.force(d, s));
            }
        }
        self.cohesion.visit(Lanes {
            kernel: self,
            block,
        })
    }

    /// The lane loop: [`PairLaw::kernel`] without branches.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // many lane arrays in lockstep: the vectorised form
    fn lanes(&self, b: &mut PairBlock, attraction: impl Fn(f64) -> f64) {
        let g = &self.geometry;
        let (k, mu, slip) = (self.stiffness, self.friction, self.slip_regularization);
        for l in 0..BLOCK {
            let dx = [b.dx[0][l], b.dx[1][l], b.dx[2][l]];
            let r2 = dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2];
            let inside = r2 < g.cut2 && r2 != 0.0;
            let r = (if inside { r2 } else { g.cut2 }).sqrt();
            let inv_r = 1.0 / r;
            let n = [dx[0] * inv_r, dx[1] * inv_r, dx[2] * inv_r];
            let s = r - g.sum_r;
            let vrel = [b.vrel[0][l], b.vrel[1][l], b.vrel[2][l]];
            let vn = vrel[0] * n[0] + vrel[1] * n[1] + vrel[2] * n[2];
            let contact = s < 0.0;
            // collision(): k delta + zeta v_n in contact.
            let fcol_c = -k * s + g.zeta * vn;
            let fcol = if contact { fcol_c } else { 0.0 };
            let fnorm = attraction(s) - fcol;
            // Friction (2.11) and torque, as in the reference.
            let fr = r * g.inv_sum_r;
            let (ai, aj) = (fr * g.radius_i, fr * g.radius_j);
            let w = [
                ai * b.wi[0][l] + aj * b.wj[0][l],
                ai * b.wi[1][l] + aj * b.wj[1][l],
                ai * b.wi[2][l] + aj * b.wj[2][l],
            ];
            let wxn = [
                w[1] * n[2] - w[2] * n[1],
                w[2] * n[0] - w[0] * n[2],
                w[0] * n[1] - w[1] * n[0],
            ];
            let vt = [
                vrel[0] - vn * n[0] + wxn[0],
                vrel[1] - vn * n[1] + wxn[1],
                vrel[2] - vn * n[2] + wxn[2],
            ];
            let vt_mag = (vt[0] * vt[0] + vt[1] * vt[1] + vt[2] * vt[2]).sqrt();
            let denom = vt_mag.max(slip);
            let slips = contact && denom > 0.0;
            let c_raw = -mu * fcol.abs() / (if denom > 0.0 { denom } else { 1.0 });
            let ft = [c_raw * vt[0], c_raw * vt[1], c_raw * vt[2]];
            let gt = [
                n[1] * ft[2] - n[2] * ft[1],
                n[2] * ft[0] - n[0] * ft[2],
                n[0] * ft[1] - n[1] * ft[0],
            ];
            // Without slip the reference's friction terms are exact zeros.
            let sel = |v: f64| if slips { v } else { 0.0 };
            let o = [
                sel(ft[0]) + fnorm * n[0],
                sel(ft[1]) + fnorm * n[1],
                sel(ft[2]) + fnorm * n[2],
                sel(gt[0] * fr),
                sel(gt[1] * fr),
                sel(gt[2] * fr),
            ];
            for (c, v) in o.into_iter().enumerate() {
                b.out[c][l] = if inside { v } else { 0.0 };
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dns::dem::contact::Side;
    use crate::dns::dem::{Cohesion, DemParams, DemSolver, ParticleSet};
    use rand::{RngExt, SeedableRng};

    /// The batched kernel equals the scalar reference bit for bit, in and out of contact and
    /// cohesion range, sliding and sticking, for every cohesion law it handles.
    #[test]
    fn block_kernel_equals_the_reference_bit_for_bit() {
        let d = 20e-6;
        let set = ParticleSet::equal_spheres(vec![[0.0; 3]], d, 2650.0).unwrap();
        let m = set.mass[0];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for cohesion in [Cohesion::None, Cohesion::Hamaker, Cohesion::Gu] {
            let params = DemParams {
                cohesion,
                hamaker: 1e-20,
                ..DemParams::default()
            };
            let solver = DemSolver::new(params, &set, None).unwrap();
            let law = *solver.law();
            let fast = MonoKernel::new(&law, d, m).unwrap();
            let mut block = PairBlock::default();
            let mut want = Vec::new();
            for l in 0..BLOCK {
                // Gaps from -1 % to +30 % of d_p (beyond s_max = d_p/4), a few exactly special.
                let gap = match l {
                    0 => 0.0,
                    1 => law.range_gap(d),
                    2 => -d,
                    // Mostly overlaps without cohesion (its range ends at contact).
                    _ if cohesion == Cohesion::None => d * (rng.random::<f64>() * 0.012 - 0.01),
                    _ => d * (rng.random::<f64>() * 0.31 - 0.01),
                };
                let dir = [rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5, 0.3];
                let len = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt();
                let dx = dir.map(|c| c / len * (d + gap));
                let mut v = || {
                    let speed = if l % 3 == 0 { 1e-9 } else { 1e-2 };
                    [0; 3].map(|_| speed * (rng.random::<f64>() - 0.5))
                };
                let (vi, vj) = (v(), v());
                let (wi, wj) = (v().map(|c| c / d), v().map(|c| c / d));
                block.set(l, dx, vi, vj, wi, wj);
                let side = |vel, omega| Side {
                    vel,
                    omega,
                    radius: 0.5 * d,
                    mass: m,
                };
                want.push(law.pair_force(dx, &side(vi, wi), &side(vj, wj), &mut false));
            }
            for kernel in [fast, fast.baseline()] {
                kernel.compute(&mut block);
                let mut nonzero = 0;
                for (l, w) in want.iter().enumerate() {
                    let got = block.output(l);
                    assert_eq!(
                        got.map(f64::to_bits),
                        w.map(f64::to_bits),
                        "{cohesion:?} lane {l}: {got:?} vs {w:?}"
                    );
                    nonzero += usize::from(w[0] != 0.0);
                }
                assert!(
                    nonzero > BLOCK / 2,
                    "{cohesion:?}: too few interacting lanes"
                );
            }
            // Empty lanes give zero.
            block.clear_from(0);
            fast.compute(&mut block);
            assert!(block.out.iter().flatten().all(|&v| v == 0.0));
        }
    }
}
