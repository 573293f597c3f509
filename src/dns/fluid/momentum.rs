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

use super::grid::{Grid, Wrap};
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

/// The rows of every field a row (j, k) of the kernel reads, each of length n.
struct Rows<'a> {
    u: [&'a [f64]; 5],
    v: [&'a [f64]; 5],
    w: [&'a [f64]; 5],
    qx: [&'a [f64]; 3],
    qy: [&'a [f64]; 5],
    qz: [&'a [f64]; 5],
    d: [&'a [f64]; 3],
}

// Row slots: 0 = (j, k), 1 = (j+1, k), 2 = (j-1, k), 3 = (j, k+1), 4 = (j, k-1).
// qx: 0 = (j, k), 1 = (j-1, k), 2 = (j, k-1).
// qy: 0 = (j, k), 1 = (j+1, k), 2 = (j, k-1), 3 = (j+1, k-1), 4 = (j-1, k).
// qz: 0 = (j, k), 1 = (j, k+1), 2 = (j-1, k), 3 = (j-1, k+1), 4 = (j, k-1).
// d:  0 = (j, k), 1 = (j-1, k), 2 = (j, k-1).

struct Coef {
    conv: f64,
    lap: f64,
    gd: f64,
}

/// C + V and V of the three components at position i of the row (im = i-1, ip = i+1 mod n).
#[inline(always)]
fn cell<const CONV: bool, const GRADDIV: bool>(
    r: &Rows,
    c: &Coef,
    i: usize,
    im: usize,
    ip: usize,
) -> ([f64; 3], [f64; 3]) {
    let [u0, uyp, uym, uzp, uzm] = r.u;
    let [v0, vyp, vym, vzp, vzm] = r.v;
    let [w0, wyp, wym, wzp, wzm] = r.w;
    let (uc, vc, wc) = (u0[i], v0[i], w0[i]);
    let mut vx = c.lap * (u0[ip] + u0[im] + uyp[i] + uym[i] + uzp[i] + uzm[i] - 6.0 * uc);
    let mut vy = c.lap * (v0[ip] + v0[im] + vyp[i] + vym[i] + vzp[i] + vzm[i] - 6.0 * vc);
    let mut vz = c.lap * (w0[ip] + w0[im] + wyp[i] + wym[i] + wzp[i] + wzm[i] - 6.0 * wc);
    if GRADDIV {
        let [d0, dym, dzm] = r.d;
        let dc = d0[i];
        vx += c.gd * (dc - d0[im]);
        vy += c.gd * (dc - dym[i]);
        vz += c.gd * (dc - dzm[i]);
    }
    let (mut cx, mut cy, mut cz) = (0.0, 0.0, 0.0);
    if CONV {
        let [qx0, qxym, qxzm] = r.qx;
        let [qy0, qyyp, qyzm, qyypzm, qyym] = r.qy;
        let [qz0, qzzp, qzym, qzymzp, qzzm] = r.qz;
        let (qxc, qyc, qzc) = (qx0[i], qy0[i], qz0[i]);
        // x-momentum on the u-face.
        let fxx_p = (qxc + qx0[ip]) * (uc + u0[ip]);
        let fxx_m = (qx0[im] + qxc) * (u0[im] + uc);
        let fyx_p = (qyyp[im] + qyyp[i]) * (uc + uyp[i]);
        let fyx_m = (qy0[im] + qyc) * (uym[i] + uc);
        let fzx_p = (qzzp[im] + qzzp[i]) * (uc + uzp[i]);
        let fzx_m = (qz0[im] + qzc) * (uzm[i] + uc);
        cx = -c.conv * (fxx_p - fxx_m + fyx_p - fyx_m + fzx_p - fzx_m);
        // y-momentum on the v-face.
        let fyy_p = (qyc + qyyp[i]) * (vc + vyp[i]);
        let fyy_m = (qyym[i] + qyc) * (vym[i] + vc);
        let fxy_p = (qxym[ip] + qx0[ip]) * (vc + v0[ip]);
        let fxy_m = (qxym[i] + qxc) * (v0[im] + vc);
        let fzy_p = (qzymzp[i] + qzzp[i]) * (vc + vzp[i]);
        let fzy_m = (qzym[i] + qzc) * (vzm[i] + vc);
        cy = -c.conv * (fyy_p - fyy_m + fxy_p - fxy_m + fzy_p - fzy_m);
        // z-momentum on the w-face.
        let fzz_p = (qzc + qzzp[i]) * (wc + wzp[i]);
        let fzz_m = (qzzm[i] + qzc) * (wzm[i] + wc);
        let fxz_p = (qxzm[ip] + qx0[ip]) * (wc + w0[ip]);
        let fxz_m = (qxzm[i] + qxc) * (w0[im] + wc);
        let fyz_p = (qyypzm[i] + qyyp[i]) * (wc + wyp[i]);
        let fyz_m = (qyzm[i] + qyc) * (wym[i] + wc);
        cz = -c.conv * (fzz_p - fzz_m + fxz_p - fxz_m + fyz_p - fyz_m);
    }
    ([cx + vx, cy + vy, cz + vz], [vx, vy, vz])
}

/// Row (j, k) of a field on the n^3 grid.
#[inline(always)]
fn row(a: &[f64], n: usize, j: usize, k: usize) -> &[f64] {
    let o = n * (j + n * k);
    &a[o..o + n]
}

fn plane<const CONV: bool, const GRADDIV: bool>(
    inp: &MomentumInput,
    k: usize,
    px: &mut [f64],
    py: &mut [f64],
    pz: &mut [f64],
) -> [f64; NSUM] {
    let n = inp.n;
    let [qx, qy, qz] = inp.q;
    let [u, v, w] = inp.u;
    let divu = inp.divu.unwrap_or(&[]);
    let idx = 1.0 / inp.dx;
    let coef = Coef {
        conv: 0.25 * idx,
        lap: inp.nu * idx * idx,
        gd: inp.nu * idx / 3.0,
    };
    let wr = inp.wrap;
    let (kp, km) = (wr.plus[k], wr.minus[k]);
    let mut s = [0.0; NSUM];
    for j in 0..n {
        let (jp, jm) = (wr.plus[j], wr.minus[j]);
        let five = |a| {
            [
                row(a, n, j, k),
                row(a, n, jp, k),
                row(a, n, jm, k),
                row(a, n, j, kp),
                row(a, n, j, km),
            ]
        };
        let row = |a, jj, kk| row(a, n, jj, kk);
        let rows = Rows {
            u: five(u),
            v: five(v),
            w: five(w),
            qx: [row(qx, j, k), row(qx, jm, k), row(qx, j, km)],
            qy: [
                row(qy, j, k),
                row(qy, jp, k),
                row(qy, j, km),
                row(qy, jp, km),
                row(qy, jm, k),
            ],
            qz: [
                row(qz, j, k),
                row(qz, j, kp),
                row(qz, jm, k),
                row(qz, jm, kp),
                row(qz, j, km),
            ],
            d: if GRADDIV {
                [row(divu, j, k), row(divu, jm, k), row(divu, j, km)]
            } else {
                [&[][..]; 3]
            },
        };
        let ox = &mut px[j * n..(j + 1) * n];
        let oy = &mut py[j * n..(j + 1) * n];
        let oz = &mut pz[j * n..(j + 1) * n];
        // Viscous part kept per row for the work sums, which run after the (vectorisable)
        // stencil loop so that no floating-point reduction sits inside it.
        let mut vis = [[0.0f64; Grid::MAX_N]; 3];
        {
            let [vx, vy, vz] = &mut vis;
            let (vx, vy, vz) = (&mut vx[..n], &mut vy[..n], &mut vz[..n]);
            let mut put = |i: usize, (t, vv): ([f64; 3], [f64; 3])| {
                ox[i] = t[0];
                oy[i] = t[1];
                oz[i] = t[2];
                vx[i] = vv[0];
                vy[i] = vv[1];
                vz[i] = vv[2];
            };
            put(0, cell::<CONV, GRADDIV>(&rows, &coef, 0, n - 1, 1));
            for i in 1..n - 1 {
                put(i, cell::<CONV, GRADDIV>(&rows, &coef, i, i - 1, i + 1));
            }
            put(n - 1, cell::<CONV, GRADDIV>(&rows, &coef, n - 1, n - 2, 0));
        }
        let (mut sw, mut sv, mut su2) = (0.0, 0.0, 0.0);
        let (u0, v0, w0) = (rows.u[0], rows.v[0], rows.w[0]);
        for i in 0..n {
            let (uc, vc, wc) = (u0[i], v0[i], w0[i]);
            sw += uc * ox[i] + vc * oy[i] + wc * oz[i];
            sv += uc * vis[0][i] + vc * vis[1][i] + wc * vis[2][i];
            su2 += uc * uc + vc * vc + wc * wc;
        }
        s[S_WORK] += sw;
        s[S_VISC] += sv;
        s[S_U2] += su2;
        if CONV {
            let q0 = [rows.qx[0], rows.qy[0], rows.qz[0]];
            for d in 0..3 {
                s[S_Q + d] += q0[d].iter().sum::<f64>();
            }
        }
    }
    s
}

/// Cell-centred divergence of a face field times `scale`:
/// scale (fx[i+1]-fx[i] + fy[j+1]-fy[j] + fz[k+1]-fz[k]) / dx.
pub(crate) fn divergence_scaled(
    n: usize,
    dx: f64,
    scale: f64,
    wrap: &Wrap,
    f: [&[f64]; 3],
    out: &mut [f64],
) {
    let pl = n * n;
    let [fx, fy, fz] = f;
    let c = scale / dx;
    out.par_chunks_mut(pl).enumerate().for_each(|(k, o)| {
        let kp = wrap.plus[k];
        for j in 0..n {
            let jp = wrap.plus[j];
            let x0 = row(fx, n, j, k);
            let y0 = row(fy, n, j, k);
            let y1 = row(fy, n, jp, k);
            let z0 = row(fz, n, j, k);
            let z1 = row(fz, n, j, kp);
            let o = &mut o[j * n..(j + 1) * n];
            for i in 0..n - 1 {
                o[i] = c * (x0[i + 1] - x0[i] + y1[i] - y0[i] + z1[i] - z0[i]);
            }
            let i = n - 1;
            o[i] = c * (x0[0] - x0[i] + y1[i] - y0[i] + z1[i] - z0[i]);
        }
    });
}

/// Cell-centred divergence of a face field (1/s for velocities).
pub(crate) fn divergence(n: usize, dx: f64, wrap: &Wrap, f: [&[f64]; 3], out: &mut [f64]) {
    divergence_scaled(n, dx, 1.0, wrap, f, out);
}

/// max over cells of |div f + da| (NaN if any is NaN) and max |f| per component.
pub(crate) fn divergence_check(
    n: usize,
    dx: f64,
    wrap: &Wrap,
    f: [&[f64]; 3],
    da: Option<&[f64]>,
) -> (f64, [f64; 3]) {
    let [fx, fy, fz] = f;
    let c = 1.0 / dx;
    let per: Vec<(f64, [f64; 3])> = (0..n)
        .into_par_iter()
        .map(|k| {
            let kp = wrap.plus[k];
            let mut dm = 0.0f64;
            let mut nan = false;
            let mut vm = [0.0f64; 3];
            for j in 0..n {
                let jp = wrap.plus[j];
                let x0 = row(fx, n, j, k);
                let y0 = row(fy, n, j, k);
                let y1 = row(fy, n, jp, k);
                let z0 = row(fz, n, j, k);
                let z1 = row(fz, n, j, kp);
                let d = da.map(|d| row(d, n, j, k));
                for i in 0..n {
                    let ip = if i + 1 == n { 0 } else { i + 1 };
                    let mut r = c * (x0[ip] - x0[i] + y1[i] - y0[i] + z1[i] - z0[i]);
                    if let Some(d) = d {
                        r += d[i];
                    }
                    let r = r.abs();
                    nan |= r.is_nan();
                    dm = dm.max(r);
                    vm[0] = vm[0].max(x0[i].abs());
                    vm[1] = vm[1].max(y0[i].abs());
                    vm[2] = vm[2].max(z0[i].abs());
                }
            }
            (if nan { f64::NAN } else { dm }, vm)
        })
        .collect();
    let mut dm = 0.0f64;
    let mut vm = [0.0f64; 3];
    for (d, v) in per {
        dm = if d.is_nan() || dm.is_nan() {
            f64::NAN
        } else {
            dm.max(d)
        };
        for c in 0..3 {
            vm[c] = vm[c].max(v[c]);
        }
    }
    (dm, vm)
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
