//! The end of the step in one pass: the projection q^{n+1} = q* - (dt/rho) grad p of (2.1),
//! the velocity u^{n+1} = q^{n+1} / alpha_face^{n+1} where alpha varies, and the checks of the
//! result: the constraint residual max |div q^{n+1} + d alpha/dt - <d alpha/dt>|, non-finite
//! values, and the largest |q| and |u| of each component (the next step's CFL bound, so that
//! no further pass over the velocity is needed before it). Where alpha varies the residual is
//! that of the mass flux the next step will use, q = alpha_face u^{n+1} (it differs from
//! q^{n+1} by the rounding of u = q / alpha), and the pass also writes that q and div u^{n+1}.
//!
//! Slabs of [`SLAB`] planes as in [`super::predictor`]: the residual of cell plane k needs
//! q^{n+1} on plane k+1, so it runs one plane behind, and the last cell plane of each slab
//! after all slabs are done. Maxima do not depend on the order of evaluation, so the result
//! does not depend on the number of threads.

use super::grid::Wrap;
use super::momentum::{divergence_plane, divergence_row, face_values_row, plane_of};
use super::predictor::{SLAB, slab_boundary_divergence};
use super::pressure::subtract_gradient_plane;
use super::reduce::{lane_sum, lane_sums3};
use rayon::prelude::*;

/// What the pass measured.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Checked {
    /// max |div q^{n+1} + da| over the cells (1/s); NaN if any value was not finite.
    pub divergence_max: f64,
    /// max |q| = max |alpha_face u| per component (m/s).
    pub max_flux: [f64; 3],
    /// max |u| per component (m/s).
    pub max_velocity: [f64; 3],
    /// max over cells of the cell speed ([`cell_speed_plane`]) of u (m/s).
    pub max_cell_speed: f64,
    /// Per plane and component d: [sum u_d, sum q_d, sum u_d q_d] at index 3 d, with
    /// q = alpha_face u recomputed from the new u as the next step's setup computes it (sum q
    /// = sum u without `porous`; the third is then not computed): the means the next step needs,
    /// bit for bit as [`super::reduce::grid_sums3`] would give them.
    pub plane_sums: Vec<[f64; 9]>,
}

/// Where alpha varies: the cell alpha at t^{n+1} (its face values are made row by row as the
/// pass needs them, [`face_values_row`], instead of being stored and read back) and the fields
/// that receive the mass flux q = alpha_face u^{n+1} and div u^{n+1} (what the next step's
/// predictor needs, computed here while the planes are in cache, with the arithmetic of the
/// separate passes).
pub(crate) struct Porous<'a> {
    pub alpha: &'a [f64],
    pub q_out: [&'a mut [f64]; 3],
    /// Cell-centred div u^{n+1} (1/s).
    pub divu_out: &'a mut [f64],
}

/// max(m, |a_i|) over `a`, in four independent lanes (the comparison form `x > m` maps onto
/// the packed max instruction; NaN are skipped here and caught by the residual sum).
#[inline(always)]
fn abs_max(a: &[f64], m: f64) -> f64 {
    let mut l = [m; 4];
    let mut it = a.chunks_exact(4);
    for c in &mut it {
        for t in 0..4 {
            let x = c[t].abs();
            l[t] = if x > l[t] { x } else { l[t] };
        }
    }
    let mut m = l[0].max(l[1]).max(l[2].max(l[3]));
    for x in it.remainder() {
        m = m.max(x.abs());
    }
    m
}

/// max(m, largest cell speed of one cell plane): per cell, the sum over d of the larger |u_d| of
/// its two d-faces (the faces i and i+1, j and j+1, k and k+1 of cell (i, j, k)); `u`, `v`,
/// `w0` on the cell plane and `w1` on the plane above. The CFL measure
/// [`super::params::CflMeasure::Pointwise`]. NaN are skipped (the residual sum catches them).
pub(crate) fn cell_speed_plane(n: usize, wrap: &Wrap, f: [&[f64]; 4], m: f64) -> f64 {
    let [u, v, w0, w1] = f;
    let mut l = [m; 4];
    let mut m = m;
    for j in 0..n {
        let jp = wrap.plus[j];
        let r = j * n..(j + 1) * n;
        let (ur, v0, v1) = (&u[r.clone()], &v[r.clone()], &v[jp * n..(jp + 1) * n]);
        let (a, b) = (&w0[r.clone()], &w1[r]);
        let at = |i: usize, ip: usize| {
            ur[i].abs().max(ur[ip].abs())
                + v0[i].abs().max(v1[i].abs())
                + a[i].abs().max(b[i].abs())
        };
        // four lanes over i < n - 1 (vectorises), then the periodic last cell
        let mut i = 0;
        while i + 4 < n {
            for (t, lt) in l.iter_mut().enumerate() {
                let x = at(i + t, i + t + 1);
                *lt = if x > *lt { x } else { *lt };
            }
            i += 4;
        }
        while i + 1 < n {
            let x = at(i, i + 1);
            m = if x > m { x } else { m };
            i += 1;
        }
        let x = at(n - 1, 0);
        m = if x > m { x } else { m };
    }
    l[0].max(l[1]).max(l[2].max(l[3])).max(m)
}

/// Residual of one cell plane: (max, sum) of |c div f + da| with `fx`, `fy`, `fz0` on the
/// plane and `fz1` on the plane above; `row` is scratch of n values.
#[allow(clippy::too_many_arguments)]
fn residual_plane(
    n: usize,
    c: f64,
    wrap: &Wrap,
    f: [&[f64]; 4],
    da: Option<(&[f64], f64)>,
    row: &mut [f64],
    acc: &mut (f64, f64),
) {
    let [fx, fy, fz0, fz1] = f;
    for j in 0..n {
        let jp = wrap.plus[j];
        let rj = j * n..(j + 1) * n;
        divergence_row(
            row,
            c,
            &fx[rj.clone()],
            &fy[rj.clone()],
            &fy[jp * n..(jp + 1) * n],
            &fz0[rj.clone()],
            &fz1[rj.clone()],
        );
        if let Some((d, off)) = da {
            for (r, d) in row.iter_mut().zip(&d[rj]) {
                *r += d - off;
            }
        }
        let mut s = 0.0;
        for r in row.iter() {
            s += r.abs();
        }
        acc.1 += s;
        acc.0 = abs_max(row, acc.0);
    }
}

/// Per-slab result: residual (max, sum), max |q|, max |u|, max cell speed, per-plane sums.
type SlabOut = ((f64, f64), [f64; 3], [f64; 3], f64, Vec<[f64; 9]>);

/// The slab starting at plane `k0`: projection, u = q/alpha, maxima, interior residuals.
#[allow(clippy::too_many_arguments)]
fn slab(
    n: usize,
    c_grad: f64,
    c_div: f64,
    wrap: &Wrap,
    p: &[f64],
    k0: usize,
    u: [&mut [f64]; 3],
    mut porous: Option<Porous>,
    da: Option<(&[f64], f64)>,
) -> SlabOut {
    let pl = n * n;
    let [ux, uy, uz] = u;
    let planes = ux.len() / pl;
    let mut row = vec![0.0; n];
    let mut alpha_row = vec![0.0; n];
    let mut acc = (0.0f64, 0.0f64);
    let (mut mq, mut mu) = ([0.0f64; 3], [0.0f64; 3]);
    let mut speed = 0.0f64;
    let mut sums = vec![[0.0; 9]; planes];
    for (kl, plane_sums) in sums.iter_mut().enumerate() {
        let k = k0 + kl;
        let r = kl * pl..(kl + 1) * pl;
        subtract_gradient_plane(
            n,
            c_grad,
            wrap,
            p,
            k,
            [&mut ux[r.clone()], &mut uy[r.clone()], &mut uz[r.clone()]],
        );
        let up: [&mut [f64]; 3] = [&mut ux[r.clone()], &mut uy[r.clone()], &mut uz[r.clone()]];
        match &mut porous {
            Some(Porous {
                alpha, q_out: q, ..
            }) => {
                for (d, u) in up.into_iter().enumerate() {
                    let qd = &mut q[d][r.clone()];
                    for j in 0..n {
                        face_values_row(n, wrap, alpha, d, j, k, &mut alpha_row);
                        let rj = j * n..(j + 1) * n;
                        // u = q* / alpha_face, then q of the next step: alpha_face u of the new u
                        for ((u, q), a) in u[rj.clone()].iter_mut().zip(&mut qd[rj]).zip(&alpha_row)
                        {
                            *u /= a;
                            *q = a * *u;
                        }
                    }
                    mu[d] = abs_max(u, mu[d]);
                    mq[d] = abs_max(qd, mq[d]);
                    let [su, sq, suq] = lane_sums3(u, qd);
                    plane_sums[3 * d..3 * d + 3].copy_from_slice(&[su, sq, suq]);
                }
            }
            None => {
                for (d, u) in up.into_iter().enumerate() {
                    mu[d] = abs_max(u, mu[d]);
                    let su = lane_sum(u);
                    plane_sums[3 * d..3 * d + 3].copy_from_slice(&[su, su, 0.0]);
                }
            }
        }
        if kl > 0 {
            let m = kl - 1;
            speed = cell_speed_plane(
                n,
                wrap,
                [
                    plane_of(ux, pl, m),
                    plane_of(uy, pl, m),
                    plane_of(uz, pl, m),
                    plane_of(uz, pl, kl),
                ],
                speed,
            );
            if let Some(Porous { divu_out, .. }) = &mut porous {
                divergence_plane(
                    n,
                    c_div,
                    wrap,
                    plane_of(ux, pl, m),
                    plane_of(uy, pl, m),
                    plane_of(uz, pl, m),
                    plane_of(uz, pl, kl),
                    &mut divu_out[m * pl..kl * pl],
                );
            }
            let f: [&[f64]; 3] = match &porous {
                Some(Porous { q_out: q, .. }) => [&*q[0], &*q[1], &*q[2]],
                None => [&*ux, &*uy, &*uz],
            };
            residual_plane(
                n,
                c_div,
                wrap,
                [
                    plane_of(f[0], pl, m),
                    plane_of(f[1], pl, m),
                    plane_of(f[2], pl, m),
                    plane_of(f[2], pl, kl),
                ],
                da.map(|(d, off)| (plane_of(d, pl, k - 1), off)),
                &mut row,
                &mut acc,
            );
        }
    }
    if porous.is_none() {
        mq = mu;
    }
    (acc, mq, mu, speed, sums)
}

/// The fused projection and check: `u` holds q* on entry and u^{n+1} on return; with
/// `porous`, u = q / alpha_face and its `q_out`, `divu_out` get alpha_face u and div u; `da` =
/// (rate, offset): the part (alpha^{n+1} - alpha^n)/dt - <.> of the constraint is rate - offset
/// (the offset is the mean rate where the rate is stored without it, else 0); `coef` = dt/rho.
#[allow(clippy::too_many_arguments)]
pub(crate) fn project_and_check(
    n: usize,
    dx: f64,
    coef: f64,
    wrap: &Wrap,
    p: &[f64],
    u: [&mut [f64]; 3],
    porous: Option<Porous>,
    da: Option<(&[f64], f64)>,
) -> Checked {
    let pl = n * n;
    let sl = SLAB * pl;
    let (c_grad, c_div) = (coef / dx, 1.0 / dx);
    let [ux, uy, uz] = u;
    let per: Vec<SlabOut> = match porous {
        Some(Porous {
            alpha,
            q_out,
            divu_out,
        }) => {
            let [qx, qy, qz] = q_out;
            let v = ux
                .par_chunks_mut(sl)
                .zip(uy.par_chunks_mut(sl))
                .zip(uz.par_chunks_mut(sl))
                .zip(qx.par_chunks_mut(sl))
                .zip(qy.par_chunks_mut(sl))
                .zip(qz.par_chunks_mut(sl))
                .zip(divu_out.par_chunks_mut(sl))
                .enumerate()
                .map(|(b, ((((((ux, uy), uz), qx), qy), qz), dv))| {
                    slab(
                        n,
                        c_grad,
                        c_div,
                        wrap,
                        p,
                        b * SLAB,
                        [ux, uy, uz],
                        Some(Porous {
                            alpha,
                            q_out: [qx, qy, qz],
                            divu_out: dv,
                        }),
                        da,
                    )
                })
                .collect();
            slab_boundary_divergence(n, c_div, wrap, [&*ux, &*uy, &*uz], divu_out);
            let f = [&*qx, &*qy, &*qz];
            boundaries(n, c_div, wrap, f, [&*ux, &*uy, &*uz], da, v)
        }
        None => {
            let v = ux
                .par_chunks_mut(sl)
                .zip(uy.par_chunks_mut(sl))
                .zip(uz.par_chunks_mut(sl))
                .enumerate()
                .map(|(b, ((ux, uy), uz))| {
                    slab(n, c_grad, c_div, wrap, p, b * SLAB, [ux, uy, uz], None, da)
                })
                .collect();
            let f = [&*ux, &*uy, &*uz];
            boundaries(n, c_div, wrap, f, f, da, v)
        }
    };
    let mut out = Checked {
        divergence_max: 0.0,
        max_flux: [0.0; 3],
        max_velocity: [0.0; 3],
        max_cell_speed: 0.0,
        plane_sums: Vec::with_capacity(n),
    };
    let mut sum = 0.0;
    for ((m, s), q, u, c, ps) in per {
        out.plane_sums.extend(ps);
        out.divergence_max = out.divergence_max.max(m);
        out.max_cell_speed = out.max_cell_speed.max(c);
        sum += s;
        for d in 0..3 {
            out.max_flux[d] = out.max_flux[d].max(q[d]);
            out.max_velocity[d] = out.max_velocity[d].max(u[d]);
        }
    }
    if !sum.is_finite() || out.max_velocity.iter().any(|x| !x.is_finite()) {
        out.divergence_max = f64::NAN;
    }
    out
}

/// Adds the residual (of the flux `f`) and the cell speed (of the velocity `u`) of each slab's
/// last cell plane (its upper face plane is the next slab's).
fn boundaries(
    n: usize,
    c: f64,
    wrap: &Wrap,
    f: [&[f64]; 3],
    u: [&[f64]; 3],
    da: Option<(&[f64], f64)>,
    mut per: Vec<SlabOut>,
) -> Vec<SlabOut> {
    let pl = n * n;
    per.par_iter_mut().enumerate().for_each(|(b, out)| {
        let k = (b * SLAB + SLAB).min(n) - 1;
        let kp = wrap.plus[k];
        let mut row = vec![0.0; n];
        residual_plane(
            n,
            c,
            wrap,
            [
                plane_of(f[0], pl, k),
                plane_of(f[1], pl, k),
                plane_of(f[2], pl, k),
                plane_of(f[2], pl, kp),
            ],
            da.map(|(d, off)| (plane_of(d, pl, k), off)),
            &mut row,
            &mut out.0,
        );
        out.3 = cell_speed_plane(
            n,
            wrap,
            [
                plane_of(u[0], pl, k),
                plane_of(u[1], pl, k),
                plane_of(u[2], pl, k),
                plane_of(u[2], pl, kp),
            ],
            out.3,
        );
    });
    per
}

/// max over cells of the cell speed of (`u`, `v`, `w`) ([`cell_speed_plane`]), in a pass of its
/// own: the same value, bit for bit, as the fused pass's `max_cell_speed`.
pub(crate) fn max_cell_speed(n: usize, wrap: &Wrap, u: [&[f64]; 3]) -> f64 {
    let pl = n * n;
    (0..n)
        .into_par_iter()
        .map(|k| {
            cell_speed_plane(
                n,
                wrap,
                [
                    plane_of(u[0], pl, k),
                    plane_of(u[1], pl, k),
                    plane_of(u[2], pl, k),
                    plane_of(u[2], pl, wrap.plus[k]),
                ],
                0.0,
            )
        })
        .reduce(|| 0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dns::fluid::momentum::tests::noise;
    use crate::dns::fluid::momentum::{divergence, divergence_check};
    use crate::dns::fluid::pressure::subtract_gradient;

    /// The fused pass against projection, division and check done separately.
    #[test]
    fn fused_projection_equals_separate_passes() {
        for (n, var) in [(11usize, false), (10, true), (17, true)] {
            let dx = 0.2;
            let c = n * n * n;
            let wrap = Wrap::new(n);
            let p = noise(c, 5);
            let u0 = [noise(c, 1), noise(c, 2), noise(c, 3)];
            let alpha: Vec<f64> = noise(c, 20).iter().map(|x| 0.7 + 0.2 * x).collect();
            let mut af = [vec![0.0; c], vec![0.0; c], vec![0.0; c]];
            {
                let [x, y, z] = &mut af;
                crate::dns::fluid::momentum::cell_to_faces(n, &wrap, &alpha, [x, y, z], None);
            }
            // the face values against the formula
            let id = |i: usize, j: usize, k: usize| i % n + n * (j % n + n * (k % n));
            for (i, j, k) in [(0, 0, 0), (n - 1, 2, 3), (4, n - 1, 0), (1, 0, n - 1)] {
                let a = |i, j, k| alpha[id(i, j, k)];
                let s = id(i, j, k);
                assert_eq!(af[0][s], 0.5 * (a(i + n - 1, j, k) + a(i, j, k)));
                assert_eq!(af[1][s], 0.5 * (a(i, j + n - 1, k) + a(i, j, k)));
                assert_eq!(af[2][s], 0.5 * (a(i, j, k + n - 1) + a(i, j, k)));
            }
            let da = noise(c, 30);
            // Separate.
            let mut r = u0.clone();
            {
                let [a, b, e] = &mut r;
                subtract_gradient(n, dx, 0.3, &wrap, &p, [a, b, e]);
            }
            let mut q_ref = r.clone();
            if var {
                for d in 0..3 {
                    for s in 0..c {
                        r[d][s] /= af[d][s];
                        q_ref[d][s] = af[d][s] * r[d][s];
                    }
                }
            }
            let mut divu_ref = vec![0.0; c];
            divergence(n, dx, &wrap, [&r[0], &r[1], &r[2]], &mut divu_ref);
            let (dm_ref, vq_ref) =
                divergence_check(n, dx, &wrap, [&q_ref[0], &q_ref[1], &q_ref[2]], Some(&da));
            let vu_ref: Vec<f64> = r
                .iter()
                .map(|a| a.iter().fold(0.0f64, |m, x| m.max(x.abs())))
                .collect();
            // Fused.
            let mut u = u0.clone();
            let mut q = [vec![0.0; c], vec![0.0; c], vec![0.0; c]];
            let mut divu = vec![0.0; c];
            let got = {
                let [a, b, e] = &mut u;
                let [x, y, z] = &mut q;
                let porous = var.then_some(Porous {
                    alpha: &alpha,
                    q_out: [x, y, z],
                    divu_out: &mut divu,
                });
                project_and_check(n, dx, 0.3, &wrap, &p, [a, b, e], porous, Some((&da, 0.0)))
            };
            assert_eq!(u, r, "u (n = {n}, var = {var})");
            if var {
                assert_eq!(q, q_ref);
                assert_eq!(divu, divu_ref);
            }
            assert_eq!(got.divergence_max, dm_ref, "residual (n = {n})");
            assert_eq!(got.max_flux, vq_ref);
            assert_eq!(got.max_velocity.to_vec(), vu_ref);
            // The cell speed against a naive loop over cells and their six faces.
            let id = |i: usize, j: usize, k: usize| i % n + n * (j % n + n * (k % n));
            let mut speed_ref = 0.0f64;
            for k in 0..n {
                for j in 0..n {
                    for i in 0..n {
                        let f = |d: usize, a: usize| r[d][a].abs();
                        let s = f(0, id(i, j, k)).max(f(0, id(i + 1, j, k)))
                            + f(1, id(i, j, k)).max(f(1, id(i, j + 1, k)))
                            + f(2, id(i, j, k)).max(f(2, id(i, j, k + 1)));
                        speed_ref = speed_ref.max(s);
                    }
                }
            }
            assert_eq!(got.max_cell_speed, speed_ref, "cell speed (n = {n})");
            assert_eq!(
                max_cell_speed(n, &wrap, [&r[0], &r[1], &r[2]]),
                speed_ref,
                "separate pass (n = {n})"
            );
            // A NaN anywhere is reported.
            let mut bad = u0.clone();
            bad[1][c / 2] = f64::NAN;
            let [a, b, e] = &mut bad;
            let got = project_and_check(n, dx, 0.3, &wrap, &p, [a, b, e], None, None);
            assert!(got.divergence_max.is_nan());
        }
    }
}
