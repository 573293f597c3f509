//! Convection and viscous stress of the alpha u equation (2.2) on the MAC grid, fused in one
//! pass over k-planes.
//!
//! Convection, conservative divergence form (Morinishi et al. 1998, "Div." with second-order
//! interpolation): for the x-momentum on the u-face (i, j, k)
//!
//! ```text
//! C_x = -[ Fxx(i) - Fxx(i-1) + Fyx(j+1) - Fyx(j) + Fzx(k+1) - Fzx(k) ] / dx
//! Fxx(i)  = (qx[i] + qx[i+1])/2  (u[i] + u[i+1])/2          at the cell centre
//! Fyx(j)  = (qy[i-1,j] + qy[i,j])/2 (u[i,j-1] + u[i,j])/2   at the (x, y) edge
//! ```
//!
//! with the mass flux q = alpha u on the faces (alpha averaged from the two cells beside the
//! face). It conserves momentum exactly and, when div q = 0 holds discretely, kinetic energy:
//! sum over faces of u . C = 0 to round-off (tested).
//!
//! Viscous stress: div(nu (grad u + grad u^T - 2/3 (div u) I)). On a uniform periodic MAC grid
//! the discrete differences commute, so the x-component of div(grad u^T) is D_x(div u) exactly
//! and the conservative stress divergence equals `nu (lap u + 1/3 grad(div u))` with the
//! compact 7-point Laplacian, to round-off (tested against the stress-tensor form). The
//! grad(div u) part is evaluated only when alpha varies: with alpha = 1 the projected field is
//! discretely solenoidal and that term is round-off.

use super::grid::Wrap;
use rayon::prelude::*;

/// Per-plane sums of the momentum pass, reduced in plane order.
pub(crate) const NSUM: usize = 6;
/// Index of sum u.(C+V) over faces.
pub(crate) const S_WORK: usize = 0;
/// Index of sum u.V (viscous work, the negative of the discrete dissipation).
pub(crate) const S_VISC: usize = 1;
/// Index of sum |u|^2.
pub(crate) const S_U2: usize = 2;
/// Indices of sum q_x, q_y, q_z.
pub(crate) const S_Q: usize = 3;

/// Inputs of the fused kernel.
pub(crate) struct MomentumInput<'a> {
    pub n: usize,
    pub dx: f64,
    pub nu: f64,
    pub wrap: &'a Wrap,
    /// Mass flux alpha u on faces (equal to `u` for alpha = 1).
    pub q: [&'a [f64]; 3],
    /// Velocity on faces.
    pub u: [&'a [f64]; 3],
    /// Cell-centred div u, only where alpha varies.
    pub divu: Option<&'a [f64]>,
    /// Add the convective term (false: viscous term only).
    pub convection: bool,
}

/// Writes C + V (m/s^2) of the three components into `out` and the per-plane sums into `sums`.
pub(crate) fn momentum_rhs(inp: &MomentumInput, out: [&mut [f64]; 3], sums: &mut [[f64; NSUM]]) {
    let n = inp.n;
    let pl = n * n;
    let [ox, oy, oz] = out;
    ox.par_chunks_mut(pl)
        .zip(oy.par_chunks_mut(pl))
        .zip(oz.par_chunks_mut(pl))
        .zip(sums.par_iter_mut())
        .enumerate()
        .for_each(|(k, (((px, py), pz), s))| {
            *s = match (inp.convection, inp.divu.is_some()) {
                (true, false) => plane::<true, false>(inp, k, px, py, pz),
                (true, true) => plane::<true, true>(inp, k, px, py, pz),
                (false, false) => plane::<false, false>(inp, k, px, py, pz),
                (false, true) => plane::<false, true>(inp, k, px, py, pz),
            };
        });
}

#[inline(always)]
fn plane<const CONV: bool, const GRADDIV: bool>(
    inp: &MomentumInput,
    k: usize,
    px: &mut [f64],
    py: &mut [f64],
    pz: &mut [f64],
) -> [f64; NSUM] {
    let n = inp.n;
    let pl = n * n;
    let [qx, qy, qz] = inp.q;
    let [u, v, w] = inp.u;
    let divu = inp.divu.unwrap_or(&[]);
    let idx = 1.0 / inp.dx;
    let c_conv = 0.25 * idx;
    let c_lap = inp.nu * idx * idx;
    let c_gd = inp.nu * idx / 3.0;
    let (ip, im) = (&inp.wrap.plus, &inp.wrap.minus);
    let kp = ip[k] * pl;
    let km = im[k] * pl;
    let k0 = k * pl;
    let mut s = [0.0; NSUM];
    for j in 0..n {
        let j0 = j * n;
        let jp = ip[j] * n;
        let jm = im[j] * n;
        let (mut sw, mut sv, mut su2) = (0.0, 0.0, 0.0);
        let (mut sqx, mut sqy, mut sqz) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let (i1, i0) = (ip[i], im[i]);
            let c = i + j0 + k0;
            let xp = i1 + j0 + k0;
            let xm = i0 + j0 + k0;
            let yp = i + jp + k0;
            let ym = i + jm + k0;
            let zp = i + j0 + kp;
            let zm = i + j0 + km;
            let (uc, vc, wc) = (u[c], v[c], w[c]);
            // Viscous: nu lap u (+ nu/3 grad div u).
            let mut vx = c_lap * (u[xp] + u[xm] + u[yp] + u[ym] + u[zp] + u[zm] - 6.0 * uc);
            let mut vy = c_lap * (v[xp] + v[xm] + v[yp] + v[ym] + v[zp] + v[zm] - 6.0 * vc);
            let mut vz = c_lap * (w[xp] + w[xm] + w[yp] + w[ym] + w[zp] + w[zm] - 6.0 * wc);
            if GRADDIV {
                let d = divu[c];
                vx += c_gd * (d - divu[xm]);
                vy += c_gd * (d - divu[ym]);
                vz += c_gd * (d - divu[zm]);
            }
            let (mut cx, mut cy, mut cz) = (0.0, 0.0, 0.0);
            if CONV {
                let xmyp = i0 + jp + k0;
                let xmzp = i0 + j0 + kp;
                let xpym = i1 + jm + k0;
                let ymzp = i + jm + kp;
                let xpzm = i1 + j0 + km;
                let ypzm = i + jp + km;
                let (qxc, qyc, qzc) = (qx[c], qy[c], qz[c]);
                // x-momentum on the u-face.
                let fxx_p = (qxc + qx[xp]) * (uc + u[xp]);
                let fxx_m = (qx[xm] + qxc) * (u[xm] + uc);
                let fyx_p = (qy[xm + jp - j0] + qy[yp]) * (uc + u[yp]);
                let fyx_m = (qy[xm] + qyc) * (u[ym] + uc);
                let fzx_p = (qz[xm + kp - k0] + qz[zp]) * (uc + u[zp]);
                let fzx_m = (qz[xm] + qzc) * (u[zm] + uc);
                cx = -c_conv * (fxx_p - fxx_m + fyx_p - fyx_m + fzx_p - fzx_m);
                // y-momentum on the v-face.
                let fyy_p = (qyc + qy[yp]) * (vc + v[yp]);
                let fyy_m = (qy[ym] + qyc) * (v[ym] + vc);
                let fxy_p = (qx[xpym] + qx[xp]) * (vc + v[xp]);
                let fxy_m = (qx[ym] + qxc) * (v[xm] + vc);
                let fzy_p = (qz[ymzp] + qz[zp]) * (vc + v[zp]);
                let fzy_m = (qz[ym] + qzc) * (v[zm] + vc);
                cy = -c_conv * (fyy_p - fyy_m + fxy_p - fxy_m + fzy_p - fzy_m);
                // z-momentum on the w-face.
                let fzz_p = (qzc + qz[zp]) * (wc + w[zp]);
                let fzz_m = (qz[zm] + qzc) * (w[zm] + wc);
                let fxz_p = (qx[xpzm] + qx[xp]) * (wc + w[xp]);
                let fxz_m = (qx[zm] + qxc) * (w[xm] + wc);
                let fyz_p = (qy[ypzm] + qy[yp]) * (wc + w[yp]);
                let fyz_m = (qy[zm] + qyc) * (w[ym] + wc);
                cz = -c_conv * (fzz_p - fzz_m + fxz_p - fxz_m + fyz_p - fyz_m);
                let _ = (xmyp, xmzp);
                sqx += qxc;
                sqy += qyc;
                sqz += qzc;
            }
            let o = i + j0;
            px[o] = cx + vx;
            py[o] = cy + vy;
            pz[o] = cz + vz;
            sw += uc * (cx + vx) + vc * (cy + vy) + wc * (cz + vz);
            sv += uc * vx + vc * vy + wc * vz;
            su2 += uc * uc + vc * vc + wc * wc;
        }
        s[S_WORK] += sw;
        s[S_VISC] += sv;
        s[S_U2] += su2;
        s[S_Q] += sqx;
        s[S_Q + 1] += sqy;
        s[S_Q + 2] += sqz;
    }
    s
}

/// Cell-centred divergence of a face field: (fx[i+1]-fx[i] + fy[j+1]-fy[j] + fz[k+1]-fz[k]) / dx.
pub(crate) fn divergence(n: usize, dx: f64, wrap: &Wrap, f: [&[f64]; 3], out: &mut [f64]) {
    let pl = n * n;
    let [fx, fy, fz] = f;
    let idx = 1.0 / dx;
    out.par_chunks_mut(pl).enumerate().for_each(|(k, o)| {
        let k0 = k * pl;
        let kp = wrap.plus[k] * pl;
        for j in 0..n {
            let j0 = j * n;
            let jp = wrap.plus[j] * n;
            for i in 0..n {
                let c = i + j0 + k0;
                o[i + j0] = idx
                    * (fx[wrap.plus[i] + j0 + k0] - fx[c] + fy[i + jp + k0] - fy[c]
                        + fz[i + j0 + kp]
                        - fz[c]);
            }
        }
    });
}

/// Face values of a cell-centred field, averaged from the two cells beside each face:
/// out[0] on x-faces = (a[i-1] + a[i])/2, and so on.
pub(crate) fn cell_to_faces(n: usize, wrap: &Wrap, a: &[f64], out: [&mut [f64]; 3]) {
    let pl = n * n;
    let [ox, oy, oz] = out;
    ox.par_chunks_mut(pl)
        .zip(oy.par_chunks_mut(pl))
        .zip(oz.par_chunks_mut(pl))
        .enumerate()
        .for_each(|(k, ((px, py), pz))| {
            let k0 = k * pl;
            let km = wrap.minus[k] * pl;
            for j in 0..n {
                let j0 = j * n;
                let jm = wrap.minus[j] * n;
                for i in 0..n {
                    let c = i + j0 + k0;
                    let ac = a[c];
                    px[i + j0] = 0.5 * (a[wrap.minus[i] + j0 + k0] + ac);
                    py[i + j0] = 0.5 * (a[i + jm + k0] + ac);
                    pz[i + j0] = 0.5 * (a[i + j0 + km] + ac);
                }
            }
        });
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub fn noise(len: usize, seed: u64) -> Vec<f64> {
        let mut x = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (0..len)
            .map(|_| {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((x >> 11) as f64 / (1u64 << 53) as f64) - 0.5
            })
            .collect()
    }

    /// Naive reference: explicit flux and stress-tensor arrays, then their differences.
    fn naive(n: usize, dx: f64, nu: f64, q: [&[f64]; 3], u: [&[f64]; 3]) -> [Vec<f64>; 3] {
        let m = |i: i64| ((i % n as i64 + n as i64) % n as i64) as usize;
        let at = |f: &[f64], i: i64, j: i64, k: i64| f[m(i) + n * (m(j) + n * m(k))];
        let mut out = [
            vec![0.0; n * n * n],
            vec![0.0; n * n * n],
            vec![0.0; n * n * n],
        ];
        // Velocity gradient components on their natural points.
        // dui/dxj for i == j at cell centres, i != j at edges.
        let grad = |a: usize, b: usize, i: i64, j: i64, k: i64| -> f64 {
            // derivative of component a along b, at the point "owned" by (i,j,k):
            // a == b: cell centre (i,j,k): (u_a[+1] - u_a[0]) / dx
            // a != b: edge at lower a- and b-faces: (u_a[0] - u_a[-1 along b]) / dx
            let e = |d: usize| -> (i64, i64, i64) {
                match d {
                    0 => (1, 0, 0),
                    1 => (0, 1, 0),
                    _ => (0, 0, 1),
                }
            };
            let (bi, bj, bk) = e(b);
            if a == b {
                (at(u[a], i + bi, j + bj, k + bk) - at(u[a], i, j, k)) / dx
            } else {
                (at(u[a], i, j, k) - at(u[a], i - bi, j - bj, k - bk)) / dx
            }
        };
        let div = |i: i64, j: i64, k: i64| {
            grad(0, 0, i, j, k) + grad(1, 1, i, j, k) + grad(2, 2, i, j, k)
        };
        let tau = |a: usize, b: usize, i: i64, j: i64, k: i64| -> f64 {
            if a == b {
                nu * (2.0 * grad(a, a, i, j, k) - 2.0 / 3.0 * div(i, j, k))
            } else {
                nu * (grad(a, b, i, j, k) + grad(b, a, i, j, k))
            }
        };
        let e = |d: usize| -> (i64, i64, i64) {
            match d {
                0 => (1, 0, 0),
                1 => (0, 1, 0),
                _ => (0, 0, 1),
            }
        };
        for kk in 0..n as i64 {
            for jj in 0..n as i64 {
                for ii in 0..n as i64 {
                    for a in 0..3 {
                        let (ai, aj, ak) = e(a);
                        let mut conv = 0.0;
                        let mut visc = 0.0;
                        for b in 0..3 {
                            let (bi, bj, bk) = e(b);
                            // flux of a-momentum in direction b: at the "upper" (+b) and lower point.
                            let flux = |i: i64, j: i64, k: i64| -> f64 {
                                if a == b {
                                    // cell centre (i,j,k) for the face at (i,j,k) upper side
                                    0.25 * (at(q[a], i, j, k) + at(q[a], i + bi, j + bj, k + bk))
                                        * (at(u[a], i, j, k) + at(u[a], i + bi, j + bj, k + bk))
                                } else {
                                    // edge at the lower b-face of (i,j,k), lower a-face
                                    0.25 * (at(q[b], i - ai, j - aj, k - ak) + at(q[b], i, j, k))
                                        * (at(u[a], i - bi, j - bj, k - bk) + at(u[a], i, j, k))
                                }
                            };
                            if a == b {
                                conv -= (flux(ii, jj, kk) - flux(ii - bi, jj - bj, kk - bk)) / dx;
                                visc += (tau(a, a, ii, jj, kk)
                                    - tau(a, a, ii - bi, jj - bj, kk - bk))
                                    / dx;
                            } else {
                                conv -= (flux(ii + bi, jj + bj, kk + bk) - flux(ii, jj, kk)) / dx;
                                visc += (tau(a, b, ii + bi, jj + bj, kk + bk)
                                    - tau(a, b, ii, jj, kk))
                                    / dx;
                            }
                        }
                        out[a][m(ii) + n * (m(jj) + n * m(kk))] = conv + visc;
                    }
                }
            }
        }
        out
    }

    #[test]
    fn fused_kernel_matches_naive_flux_and_stress_tensor_form() {
        let n = 6;
        let dx = 0.1;
        let nu = 0.7;
        let c = n * n * n;
        let wrap = Wrap::new(n);
        let u = [noise(c, 1), noise(c, 2), noise(c, 3)];
        let alpha: Vec<f64> = noise(c, 4).iter().map(|x| 0.8 + 0.3 * x).collect();
        let mut af = [vec![0.0; c], vec![0.0; c], vec![0.0; c]];
        {
            let [a, b, d] = &mut af;
            cell_to_faces(n, &wrap, &alpha, [a, b, d]);
        }
        let q: Vec<Vec<f64>> = (0..3)
            .map(|a| u[a].iter().zip(&af[a]).map(|(x, y)| x * y).collect())
            .collect();
        let mut divu = vec![0.0; c];
        divergence(n, dx, &wrap, [&u[0], &u[1], &u[2]], &mut divu);
        let inp = MomentumInput {
            n,
            dx,
            nu,
            wrap: &wrap,
            q: [&q[0], &q[1], &q[2]],
            u: [&u[0], &u[1], &u[2]],
            divu: Some(&divu),
            convection: true,
        };
        let mut out = [vec![0.0; c], vec![0.0; c], vec![0.0; c]];
        let mut sums = vec![[0.0; NSUM]; n];
        {
            let [a, b, d] = &mut out;
            momentum_rhs(&inp, [a, b, d], &mut sums);
        }
        let r = naive(n, dx, nu, [&q[0], &q[1], &q[2]], [&u[0], &u[1], &u[2]]);
        for a in 0..3 {
            for s in 0..c {
                assert!(
                    (out[a][s] - r[a][s]).abs() < 1e-11 * (1.0 + r[a][s].abs()),
                    "component {a} cell {s}: {} vs {}",
                    out[a][s],
                    r[a][s]
                );
            }
        }
    }
}
