//! The AB2 predictor of the step, fused into one pass: for each row of the grid, the
//! convection + viscous stress kernel of [`super::momentum`] at t^n, the forcing (2.3) and
//! F_inter, the Adams-Bashforth update of q* and of the stored right-hand side, and, one
//! plane behind, the divergence of q* that the Poisson equation needs.
//!
//! Why fused: at 128^3 every field is 16.8 MB, far beyond the caches, and the step was bound by
//! memory traffic, not arithmetic. Written as separate passes (kernel, update, divergence) the
//! predictor streamed 29 field-sized arrays through memory; fused it streams 17 (read q^n and
//! R^{n-1}, write R^n, q* and the divergence), while the kernel's rows are still in the first
//! level cache when they are used.
//!
//! Slabs: the grid is cut into slabs of [`SLAB`] consecutive k-planes, processed in parallel,
//! planes in order inside a slab. The divergence of cell plane k needs w* on plane k+1, so it
//! is written one plane behind; the last cell plane of each slab, whose upper neighbour
//! belongs to the next slab, is done after all slabs are finished. The slab size is fixed, the
//! per-plane sums are reduced in plane order and every value is computed by the same
//! arithmetic wherever it is computed: the result does not depend on the number of threads.

use super::grid::Wrap;
use super::momentum::{self, MomentumInput, NSUM, RowSink, plane_of};
use rayon::prelude::*;

/// k-planes per slab of the fused passes (fixed: results must not depend on the threads).
pub(crate) const SLAB: usize = 8;

/// The scalars and sources of the AB2 update
/// `R^n = (C + V)^n + Q_t (q^n - <q^n>)`,
/// `q* = q^n + dt (ca R^n - cb R^{n-1}) + dt (F_inter - <F_inter>)`
/// (or, with `f_in_history`, F_inter - <F_inter> inside R^n).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Ab2<'a> {
    pub dt: f64,
    /// 1 + w/2 (1 on the first, Euler, step).
    pub ca: f64,
    /// w/2 (0 on the first step), w = dt / dt_prev.
    pub cb: f64,
    /// Forcing coefficient Q_t (1/s).
    pub q_t: f64,
    /// <q^n> per component (m/s).
    pub q_mean: [f64; 3],
    /// F_inter on the faces (m/s^2), if any.
    pub f_inter: Option<[&'a [f64]; 3]>,
    /// <F_inter> per component (m/s^2).
    pub f_mean: [f64; 3],
    /// Per plane and component: F_inter is zero there (not read; the update uses 0).
    pub f_zero: &'a [[bool; 3]],
    /// F_inter is part of R (AB2-extrapolated, [`super::solver::InterphaseScheme::Ab2`]);
    /// false adds dt (F - <F>) to q* outside the history.
    pub f_in_history: bool,
}

/// Advances each finished row of the kernel: R^n into the history slab, q* into its slab.
struct Ab2Sink<'s> {
    n: usize,
    /// Global index of the plane's first value and its index inside the slab.
    plane_start: usize,
    slab_start: usize,
    ab: &'s Ab2<'s>,
    /// q^n, whole fields.
    q: [&'s [f64]; 3],
    /// R^{n-1} in, R^n out: the slab.
    rp: [&'s mut [f64]; 3],
    /// q*: the slab.
    us: [&'s mut [f64]; 3],
}

impl RowSink for Ab2Sink<'_> {
    #[inline(always)]
    fn row(&mut self, j: usize, r: [&[f64]; 3]) {
        let n = self.n;
        let g = self.plane_start + j * n;
        let o = self.slab_start + j * n;
        let ab = self.ab;
        let k = self.plane_start / (n * n);
        let (qt, dt, ca, cb) = (ab.q_t, ab.dt, ab.ca, ab.cb);
        for d in 0..3 {
            let q = &self.q[d][g..g + n];
            let rp = &mut self.rp[d][o..o + n];
            let us = &mut self.us[d][o..o + n];
            let r = &r[d][..n];
            let qm = ab.q_mean[d];
            match ab.f_inter {
                Some(_) if ab.f_zero.get(k).is_some_and(|z| z[d]) => {
                    // F = 0 here: F - <F> = 0 - <F>, the same bits as reading the zeros.
                    let f0 = 0.0 - ab.f_mean[d];
                    if ab.f_in_history {
                        for i in 0..n {
                            let rr = r[i] + qt * (q[i] - qm) + f0;
                            us[i] = q[i] + dt * (ca * rr - cb * rp[i]);
                            rp[i] = rr;
                        }
                    } else {
                        for i in 0..n {
                            let rr = r[i] + qt * (q[i] - qm);
                            us[i] = q[i] + dt * (ca * rr - cb * rp[i]) + dt * f0;
                            rp[i] = rr;
                        }
                    }
                }
                None => {
                    for i in 0..n {
                        let rr = r[i] + qt * (q[i] - qm);
                        us[i] = q[i] + dt * (ca * rr - cb * rp[i]);
                        rp[i] = rr;
                    }
                }
                Some(f) => {
                    let f = &f[d][g..g + n];
                    let fs = ab.f_mean[d];
                    if ab.f_in_history {
                        for i in 0..n {
                            let rr = r[i] + qt * (q[i] - qm) + (f[i] - fs);
                            us[i] = q[i] + dt * (ca * rr - cb * rp[i]);
                            rp[i] = rr;
                        }
                    } else {
                        for i in 0..n {
                            let rr = r[i] + qt * (q[i] - qm);
                            us[i] = q[i] + dt * (ca * rr - cb * rp[i]) + dt * (f[i] - fs);
                            rp[i] = rr;
                        }
                    }
                }
            }
        }
    }
}

/// The divergence (times `c` = scale/dx) of the last cell plane of every slab of `out` from
/// the whole face fields `f`: the planes the slab passes leave, whose upper face plane belongs
/// to the next slab.
pub(crate) fn slab_boundary_divergence(
    n: usize,
    c: f64,
    wrap: &Wrap,
    f: [&[f64]; 3],
    out: &mut [f64],
) {
    let pl = n * n;
    out.par_chunks_mut(SLAB * pl)
        .enumerate()
        .for_each(|(b, dv)| {
            let last = dv.len() / pl - 1;
            let k = b * SLAB + last;
            let kp = wrap.plus[k];
            momentum::divergence_plane(
                n,
                c,
                wrap,
                plane_of(f[0], pl, k),
                plane_of(f[1], pl, k),
                plane_of(f[2], pl, k),
                plane_of(f[2], pl, kp),
                &mut dv[last * pl..],
            );
        });
}

/// The fused predictor: from `inp` (q^n, u^n at t^n) and `ab`, writes q* into `ustar`,
/// R^n over R^{n-1} into `rhs_prev`, `scale` div q* into `div` (cell centres) and the
/// kernel's per-plane sums at t^n into `sums`; `carries` holds one z-flux carry per slab
/// (made on first use, then reused).
#[allow(clippy::too_many_arguments)]
pub(crate) fn predict(
    inp: &MomentumInput,
    ab: &Ab2,
    rhs_prev: [&mut [f64]; 3],
    ustar: [&mut [f64]; 3],
    scale: f64,
    div: &mut [f64],
    sums: &mut [[f64; NSUM]],
    carries: &mut Vec<momentum::ZCarry>,
) {
    let n = inp.n;
    let pl = n * n;
    let sl = SLAB * pl;
    let c = scale / inp.dx;
    let wrap = inp.wrap;
    let [rx, ry, rz] = rhs_prev;
    let [ux, uy, uz] = ustar;
    let slabs = inp.n.div_ceil(SLAB);
    if carries.len() != slabs {
        *carries = (0..slabs).map(|_| momentum::ZCarry::new(n)).collect();
    }
    rx.par_chunks_mut(sl)
        .zip(ry.par_chunks_mut(sl))
        .zip(rz.par_chunks_mut(sl))
        .zip(ux.par_chunks_mut(sl))
        .zip(uy.par_chunks_mut(sl))
        .zip(uz.par_chunks_mut(sl))
        .zip(div.par_chunks_mut(sl))
        .zip(sums.par_chunks_mut(SLAB))
        .zip(carries.par_iter_mut())
        .enumerate()
        .for_each(
            |(b, ((((((((rx, ry), rz), ux), uy), uz), dv), sm), carry))| {
                let k0 = b * SLAB;
                // Nothing carries over from the last step (with one slab its last plane's upper
                // neighbour is its first plane).
                carry.reset();
                for (kl, s) in sm.iter_mut().enumerate() {
                    let k = k0 + kl;
                    {
                        let mut sink = Ab2Sink {
                            n,
                            plane_start: k * pl,
                            slab_start: kl * pl,
                            ab,
                            q: inp.q,
                            rp: [&mut *rx, &mut *ry, &mut *rz],
                            us: [&mut *ux, &mut *uy, &mut *uz],
                        };
                        *s = momentum::plane_dispatch(inp, k, &mut sink, Some(&mut *carry));
                    }
                    if kl > 0 {
                        let m = kl - 1;
                        momentum::divergence_plane(
                            n,
                            c,
                            wrap,
                            plane_of(ux, pl, m),
                            plane_of(uy, pl, m),
                            plane_of(uz, pl, m),
                            plane_of(uz, pl, kl),
                            &mut dv[m * pl..kl * pl],
                        );
                    }
                }
            },
        );
    slab_boundary_divergence(n, c, wrap, [&*ux, &*uy, &*uz], div);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dns::fluid::momentum::tests::{noise, porous_fixture};
    use crate::dns::fluid::momentum::{divergence_scaled, momentum_rhs};

    /// The fused pass against the separate kernel, update and divergence it replaces, on a
    /// grid whose last slab is partial, with and without alpha and F_inter: equal bit for bit.
    #[test]
    fn fused_predictor_equals_separate_passes() {
        for (n, var, with_f, in_history) in [
            (11usize, false, false, false),
            (10, true, true, false),
            (10, true, true, true),
            (9, false, true, true),
            (9, false, true, false),
            (8, true, false, true),
        ] {
            let dx = 0.13;
            let c = n * n * n;
            let wrap = Wrap::new(n);
            let u = [noise(c, 1), noise(c, 2), noise(c, 3)];
            let (q, divu) = if var {
                let (q, d) = porous_fixture(n, dx, &wrap, &u);
                (q, Some(d))
            } else {
                (u.to_vec(), None)
            };
            let inp = MomentumInput {
                n,
                dx,
                nu: 0.3,
                wrap: &wrap,
                q: [&q[0], &q[1], &q[2]],
                u: [&u[0], &u[1], &u[2]],
                divu: divu.as_deref(),
                convection: true,
            };
            let mut fi = [noise(c, 7), noise(c, 8), noise(c, 9)];
            // Planes 1 and 2 of the second component are zero, and flagged so.
            let pl = n * n;
            fi[1][pl..3 * pl].iter_mut().for_each(|x| *x = 0.0);
            let mut f_zero = vec![[false; 3]; n];
            f_zero[1][1] = true;
            f_zero[2][1] = true;
            let ab = Ab2 {
                dt: 0.01,
                ca: 1.3,
                cb: 0.3,
                q_t: 0.7,
                q_mean: [0.01, -0.02, 0.03],
                f_inter: if with_f {
                    Some([&fi[0], &fi[1], &fi[2]])
                } else {
                    None
                },
                f_mean: [0.1, 0.2, -0.1],
                f_zero: &f_zero,
                f_in_history: in_history,
            };
            let rp0 = [noise(c, 11), noise(c, 12), noise(c, 13)];
            // Separate passes.
            let mut r = [vec![0.0; c], vec![0.0; c], vec![0.0; c]];
            let mut sums_ref = vec![[0.0; NSUM]; n];
            {
                let [a, b, d] = &mut r;
                momentum_rhs(&inp, [a, b, d], &mut sums_ref);
            }
            let mut us_ref = [vec![0.0; c], vec![0.0; c], vec![0.0; c]];
            let mut rp_ref = rp0.clone();
            for d in 0..3 {
                for s in 0..c {
                    let mut rr = r[d][s] + ab.q_t * (q[d][s] - ab.q_mean[d]);
                    let f = if with_f { fi[d][s] - ab.f_mean[d] } else { 0.0 };
                    if in_history {
                        rr += f;
                    }
                    us_ref[d][s] = q[d][s] + ab.dt * (ab.ca * rr - ab.cb * rp_ref[d][s]);
                    if with_f && !in_history {
                        us_ref[d][s] += ab.dt * f;
                    }
                    rp_ref[d][s] = rr;
                }
            }
            let mut div_ref = vec![0.0; c];
            divergence_scaled(
                n,
                dx,
                2.5,
                &wrap,
                [&us_ref[0], &us_ref[1], &us_ref[2]],
                &mut div_ref,
            );
            // Fused.
            let mut us = [vec![0.0; c], vec![0.0; c], vec![0.0; c]];
            let mut rp = rp0.clone();
            let mut dv = vec![0.0; c];
            let mut sums = vec![[0.0; NSUM]; n];
            {
                let [a, b, d] = &mut rp;
                let [e, f, g] = &mut us;
                let mut carries = Vec::new();
                // Twice: the reused carries must not leak into the second pass.
                for _ in 0..2 {
                    let mut rp1 = rp0.clone();
                    let [a1, b1, d1] = &mut rp1;
                    predict(
                        &inp,
                        &ab,
                        [a1, b1, d1],
                        [&mut *e, &mut *f, &mut *g],
                        2.5,
                        &mut dv,
                        &mut sums,
                        &mut carries,
                    );
                }
                predict(
                    &inp,
                    &ab,
                    [a, b, d],
                    [e, f, g],
                    2.5,
                    &mut dv,
                    &mut sums,
                    &mut carries,
                );
            }
            assert_eq!(us, us_ref, "q* (n = {n}, var = {var}, F = {with_f})");
            assert_eq!(rp, rp_ref, "R^n (n = {n})");
            assert_eq!(dv, div_ref, "div q* (n = {n})");
            assert_eq!(sums, sums_ref, "sums (n = {n})");
        }
    }
}
