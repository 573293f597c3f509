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
//! face). Each flux is evaluated once per row and used for the two faces it separates (x
//! fluxes along the row, y fluxes carried from one row to the next; z fluxes are evaluated on
//! both sides, as planes run in parallel), in row passes that the compiler vectorises; the
//! arithmetic of every flux and of every sum is the same as in the cell-by-cell form, so the
//! result does not depend on this organisation. It conserves momentum exactly and, when
//! div q = 0 holds discretely, kinetic energy: sum over faces of u . C = 0 to round-off
//! (tested).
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
pub(crate) const NSUM: usize = 3;
/// Index of sum u.(C+V) over faces.
pub(crate) const S_WORK: usize = 0;
/// Index of sum u.V (viscous work, the negative of the discrete dissipation).
pub(crate) const S_VISC: usize = 1;
/// Index of sum |u|^2.
pub(crate) const S_U2: usize = 2;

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

/// Receives each finished row of one plane of the kernel: `row(j, [rx, ry, rz])` with C + V
/// (m/s^2) of row j of the three components. The plain sink stores them; the fused AB2
/// predictor ([`super::predictor`]) advances the row at once, while it is in cache.
pub(crate) trait RowSink {
    fn row(&mut self, j: usize, r: [&[f64]; 3]);
}

/// Stores the rows into the three planes of the output.
struct PlaneOut<'a> {
    n: usize,
    p: [&'a mut [f64]; 3],
}

impl RowSink for PlaneOut<'_> {
    #[inline(always)]
    fn row(&mut self, j: usize, r: [&[f64]; 3]) {
        let n = self.n;
        for (p, r) in self.p.iter_mut().zip(r) {
            p[j * n..(j + 1) * n].copy_from_slice(r);
        }
    }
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
            let mut sink = PlaneOut { n, p: [px, py, pz] };
            *s = plane_dispatch(inp, k, &mut sink, None);
        });
}

/// [`plane`] with the variant for `inp`'s switches.
#[inline(always)]
pub(crate) fn plane_dispatch<S: RowSink>(
    inp: &MomentumInput,
    k: usize,
    sink: &mut S,
    carry: Option<&mut ZCarry>,
) -> [f64; NSUM] {
    match (inp.convection, inp.divu.is_some()) {
        (true, false) => plane::<true, false, S>(inp, k, sink, carry),
        (true, true) => plane::<true, true, S>(inp, k, sink, carry),
        (false, false) => plane::<false, false, S>(inp, k, sink, carry),
        (false, true) => plane::<false, true, S>(inp, k, sink, carry),
    }
}

/// The z fluxes on the upper z-edges of every row of a plane, kept for the next plane (whose
/// lower z-edges they are) when planes run in order: half the z-flux work of a slab.
pub(crate) struct ZCarry {
    rows: [Vec<f64>; 3],
    /// The rows hold the fluxes below plane `next`.
    next: Option<usize>,
}

impl ZCarry {
    /// Empty carry for an n^3 grid.
    pub(crate) fn new(n: usize) -> Self {
        ZCarry {
            rows: [vec![0.0; n * n], vec![0.0; n * n], vec![0.0; n * n]],
            next: None,
        }
    }

    /// Forgets the kept fluxes.
    pub(crate) fn reset(&mut self) {
        self.next = None;
    }
}

/// One edge or centre flux per position of a row, the product of two face averages:
/// `out[i] = (a[i - SA] + b[i]) (c[i - SC] + d[i])` (periodic in i). Every flux of the
/// convective term has this form; the kernel evaluates each once and uses it for the two
/// faces it separates (the upper flux of one cell is the lower flux of the next).
#[inline(always)]
fn flux<const SA: bool, const SC: bool>(
    out: &mut [f64],
    a: &[f64],
    b: &[f64],
    c: &[f64],
    d: &[f64],
) {
    let n = out.len();
    let (a, b, c, d) = (&a[..n], &b[..n], &c[..n], &d[..n]);
    let am = if SA { a[n - 1] } else { a[0] };
    let cm = if SC { c[n - 1] } else { c[0] };
    out[0] = (am + b[0]) * (cm + d[0]);
    for i in 1..n {
        let ai = if SA { a[i - 1] } else { a[i] };
        let ci = if SC { c[i - 1] } else { c[i] };
        out[i] = (ai + b[i]) * (ci + d[i]);
    }
}

/// Plane k (`pl` = n^2 values) of a field on the n^3 grid.
#[inline(always)]
pub(crate) fn plane_of(a: &[f64], pl: usize, k: usize) -> &[f64] {
    &a[k * pl..(k + 1) * pl]
}

/// Row (j, k) of a field on the n^3 grid.
#[inline(always)]
fn row(a: &[f64], n: usize, j: usize, k: usize) -> &[f64] {
    let o = n * (j + n * k);
    &a[o..o + n]
}

/// Flux rows of one direction, one per momentum component (x, y, z).
type Flux3 = [Vec<f64>; 3];

fn flux3(n: usize) -> Flux3 {
    [vec![0.0; n], vec![0.0; n], vec![0.0; n]]
}

/// The y fluxes on the lower y-edges/centres of row (j, k) (the fluxes Fyx, Fyy, Fyz between
/// rows j-1 and j), into `out`.
fn y_fluxes(inp: &MomentumInput, j: usize, k: usize, out: &mut Flux3) {
    let n = inp.n;
    let (jm, km) = (inp.wrap.minus[j], inp.wrap.minus[k]);
    let [_, qy, _] = inp.q;
    let [u, v, w] = inp.u;
    let [ox, oy, oz] = out;
    let qy0 = row(qy, n, j, k);
    flux::<true, false>(ox, qy0, qy0, row(u, n, jm, k), row(u, n, j, k));
    flux::<false, false>(
        oy,
        row(qy, n, jm, k),
        qy0,
        row(v, n, jm, k),
        row(v, n, j, k),
    );
    flux::<false, false>(
        oz,
        row(qy, n, j, km),
        qy0,
        row(w, n, jm, k),
        row(w, n, j, k),
    );
}

/// The z fluxes on the lower z-edges/centres of row (j, k) (between planes k-1 and k).
fn z_fluxes(inp: &MomentumInput, j: usize, k: usize, out: &mut Flux3) {
    let n = inp.n;
    let (jm, km) = (inp.wrap.minus[j], inp.wrap.minus[k]);
    let [_, _, qz] = inp.q;
    let [u, v, w] = inp.u;
    let [ox, oy, oz] = out;
    let qz0 = row(qz, n, j, k);
    flux::<true, false>(ox, qz0, qz0, row(u, n, j, km), row(u, n, j, k));
    flux::<false, false>(
        oy,
        row(qz, n, jm, k),
        qz0,
        row(v, n, j, km),
        row(v, n, j, k),
    );
    flux::<false, false>(
        oz,
        row(qz, n, j, km),
        qz0,
        row(w, n, j, km),
        row(w, n, j, k),
    );
}

/// `out[i] = lap (a[i+1] + a[i-1] + yp[i] + ym[i] + zp[i] + zm[i] - 6 a[i])` (periodic in i):
/// the viscous term nu lap_h u of one row.
#[inline(always)]
fn laplacian_row(
    out: &mut [f64],
    lap: f64,
    a: &[f64],
    yp: &[f64],
    ym: &[f64],
    zp: &[f64],
    zm: &[f64],
) {
    let n = out.len();
    let (a, yp, ym, zp, zm) = (&a[..n], &yp[..n], &ym[..n], &zp[..n], &zm[..n]);
    let at = |i: usize, im: usize, ip: usize| {
        lap * (a[ip] + a[im] + yp[i] + ym[i] + zp[i] + zm[i] - 6.0 * a[i])
    };
    out[0] = at(0, n - 1, 1);
    for i in 1..n - 1 {
        out[i] = lap * (a[i + 1] + a[i - 1] + yp[i] + ym[i] + zp[i] + zm[i] - 6.0 * a[i]);
    }
    out[n - 1] = at(n - 1, n - 2, 0);
}

/// Adds the (nu/3) grad(div u) part of the viscous stress to the three rows.
#[inline(always)]
fn grad_div_row(
    vx: &mut [f64],
    vy: &mut [f64],
    vz: &mut [f64],
    gd: f64,
    d0: &[f64],
    dym: &[f64],
    dzm: &[f64],
) {
    let n = vx.len();
    let (vy, vz, d0, dym, dzm) = (&mut vy[..n], &mut vz[..n], &d0[..n], &dym[..n], &dzm[..n]);
    vx[0] += gd * (d0[0] - d0[n - 1]);
    for i in 1..n {
        vx[i] += gd * (d0[i] - d0[i - 1]);
    }
    for i in 0..n {
        vy[i] += gd * (d0[i] - dym[i]);
        vz[i] += gd * (d0[i] - dzm[i]);
    }
}

/// `out[i] = -conv (sum of the three flux differences) + vis[i]`, the x-flux difference
/// `fx[i+1] - fx[i]` first (X_FIRST, x-momentum) or second (y- and z-momentum), after the
/// difference `p1 - p0` of the component's own direction.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn convection_row<const X_FIRST: bool>(
    out: &mut [f64],
    vis: &[f64],
    conv: f64,
    fx: &[f64],
    p1: &[f64],
    p0: &[f64],
    q1: &[f64],
    q0: &[f64],
) {
    let n = out.len();
    let (vis, fx, p1, p0, q1, q0) = (&vis[..n], &fx[..n], &p1[..n], &p0[..n], &q1[..n], &q0[..n]);
    let at = |i: usize, ip: usize| {
        let t = if X_FIRST {
            fx[ip] - fx[i] + p1[i] - p0[i] + q1[i] - q0[i]
        } else {
            p1[i] - p0[i] + fx[ip] - fx[i] + q1[i] - q0[i]
        };
        -conv * t + vis[i]
    };
    let (head, last) = out.split_at_mut(n - 1);
    for (i, o) in head.iter_mut().enumerate() {
        *o = at(i, i + 1);
    }
    last[0] = at(n - 1, 0);
}

/// C + V of plane k, row by row into `sink`, and the plane's sums. With `carry`, the lower z
/// fluxes come from the previous plane's upper ones when that was plane k - 1, and this plane's
/// upper ones are kept (the same values either way).
fn plane<const CONV: bool, const GRADDIV: bool, S: RowSink>(
    inp: &MomentumInput,
    k: usize,
    sink: &mut S,
    mut carry: Option<&mut ZCarry>,
) -> [f64; NSUM] {
    let n = inp.n;
    let [qx, _, _] = inp.q;
    let [u, v, w] = inp.u;
    let divu = inp.divu.unwrap_or(&[]);
    let idx = 1.0 / inp.dx;
    let conv = 0.25 * idx;
    let lap = inp.nu * idx * idx;
    let gd = inp.nu * idx / 3.0;
    let wr = inp.wrap;
    let (kp, km) = (wr.plus[k], wr.minus[k]);
    let mut s = [0.0; NSUM];
    // Flux rows: x fluxes of this row, y fluxes below and above it, z fluxes below and above.
    let (mut fx, mut ylo, mut yup, mut zlo, mut zup) =
        (flux3(n), flux3(n), flux3(n), flux3(n), flux3(n));
    let mut vis = flux3(n);
    let mut out = flux3(n);
    if CONV {
        y_fluxes(inp, 0, k, &mut ylo);
    }
    for j in 0..n {
        let (jp, jm) = (wr.plus[j], wr.minus[j]);
        let r = |a, jj, kk| row(a, n, jj, kk);
        let (u0, uyp, uym, uzp, uzm) = (
            r(u, j, k),
            r(u, jp, k),
            r(u, jm, k),
            r(u, j, kp),
            r(u, j, km),
        );
        let (v0, vyp, vym, vzp, vzm) = (
            r(v, j, k),
            r(v, jp, k),
            r(v, jm, k),
            r(v, j, kp),
            r(v, j, km),
        );
        let (w0, wyp, wym, wzp, wzm) = (
            r(w, j, k),
            r(w, jp, k),
            r(w, jm, k),
            r(w, j, kp),
            r(w, j, km),
        );
        if CONV {
            let qx0 = r(qx, j, k);
            let [fxx, fxy, fxz] = &mut fx;
            flux::<true, true>(fxx, qx0, qx0, u0, u0);
            flux::<false, true>(fxy, r(qx, jm, k), qx0, v0, v0);
            flux::<false, true>(fxz, r(qx, j, km), qx0, w0, w0);
            y_fluxes(inp, jp, k, &mut yup);
            match carry.as_deref() {
                Some(c) if c.next == Some(k) => {
                    for (z, r) in zlo.iter_mut().zip(&c.rows) {
                        z.copy_from_slice(&r[j * n..(j + 1) * n]);
                    }
                }
                _ => z_fluxes(inp, j, k, &mut zlo),
            }
            z_fluxes(inp, j, kp, &mut zup);
        }
        let (d0, dym, dzm) = if GRADDIV {
            (r(divu, j, k), r(divu, jm, k), r(divu, j, km))
        } else {
            (&[][..], &[][..], &[][..])
        };
        let [ox, oy, oz] = &mut out;
        {
            // V first (kept for the work sums, which run after these vectorisable loops so
            // that no floating-point reduction sits inside them), then C + V.
            let [vx, vy, vz] = &mut vis;
            laplacian_row(vx, lap, u0, uyp, uym, uzp, uzm);
            laplacian_row(vy, lap, v0, vyp, vym, vzp, vzm);
            laplacian_row(vz, lap, w0, wyp, wym, wzp, wzm);
            if GRADDIV {
                grad_div_row(vx, vy, vz, gd, d0, dym, dzm);
            }
            if CONV {
                let [fxx, fxy, fxz] = &fx;
                let [yx0, yy0, yz0] = &ylo;
                let [yx1, yy1, yz1] = &yup;
                let [zx0, zy0, zz0] = &zlo;
                let [zx1, zy1, zz1] = &zup;
                convection_row::<true>(ox, vx, conv, fxx, yx1, yx0, zx1, zx0);
                convection_row::<false>(oy, vy, conv, fxy, yy1, yy0, zy1, zy0);
                convection_row::<false>(oz, vz, conv, fxz, zz1, zz0, yz1, yz0);
            } else {
                ox.copy_from_slice(vx);
                oy.copy_from_slice(vy);
                oz.copy_from_slice(vz);
            }
        }
        let (mut sw, mut sv, mut su2) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let (uc, vc, wc) = (u0[i], v0[i], w0[i]);
            sw += uc * ox[i] + vc * oy[i] + wc * oz[i];
            sv += uc * vis[0][i] + vc * vis[1][i] + wc * vis[2][i];
            su2 += uc * uc + vc * vc + wc * wc;
        }
        s[S_WORK] += sw;
        s[S_VISC] += sv;
        s[S_U2] += su2;
        sink.row(j, [ox, oy, oz]);
        if CONV && let Some(c) = carry.as_deref_mut() {
            for (r, z) in c.rows.iter_mut().zip(&zup) {
                r[j * n..(j + 1) * n].copy_from_slice(z);
            }
        }
        if CONV {
            // The upper y fluxes of this row are the lower ones of the next.
            std::mem::swap(&mut ylo, &mut yup);
        }
    }
    if let Some(c) = carry {
        c.next = CONV.then_some(kp);
    }
    s
}

/// One row of the cell-centred divergence: `out[i] = c (x0[i+1] - x0[i] + y1[i] - y0[i] +
/// z1[i] - z0[i])` (periodic in i), with the x row, the y rows at j and j+1 and the z rows at
/// k and k+1 of a face field. Every divergence of the solver goes through here, so the fused
/// passes and the stand-alone ones agree bit for bit.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn divergence_row(
    out: &mut [f64],
    c: f64,
    x0: &[f64],
    y0: &[f64],
    y1: &[f64],
    z0: &[f64],
    z1: &[f64],
) {
    let n = out.len();
    let (x0, y0, y1, z0, z1) = (&x0[..n], &y0[..n], &y1[..n], &z0[..n], &z1[..n]);
    for i in 0..n - 1 {
        out[i] = c * (x0[i + 1] - x0[i] + y1[i] - y0[i] + z1[i] - z0[i]);
    }
    let i = n - 1;
    out[i] = c * (x0[0] - x0[i] + y1[i] - y0[i] + z1[i] - z0[i]);
}

/// One cell plane of the divergence times `c` = scale/dx from the face planes: `fx`, `fy`
/// and `fz0` of plane k, `fz1` of plane k+1.
#[allow(clippy::too_many_arguments)]
pub(crate) fn divergence_plane(
    n: usize,
    c: f64,
    wrap: &Wrap,
    fx: &[f64],
    fy: &[f64],
    fz0: &[f64],
    fz1: &[f64],
    out: &mut [f64],
) {
    for j in 0..n {
        let jp = wrap.plus[j];
        let rj = j * n..(j + 1) * n;
        divergence_row(
            &mut out[rj.clone()],
            c,
            &fx[rj.clone()],
            &fy[rj.clone()],
            &fy[jp * n..(jp + 1) * n],
            &fz0[rj.clone()],
            &fz1[rj],
        );
    }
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
        let pk = |a, k| plane_of(a, pl, k);
        divergence_plane(n, c, wrap, pk(fx, k), pk(fy, k), pk(fz, k), pk(fz, kp), o);
    });
}

/// Cell-centred divergence of a face field (1/s for velocities).
pub(crate) fn divergence(n: usize, dx: f64, wrap: &Wrap, f: [&[f64]; 3], out: &mut [f64]) {
    divergence_scaled(n, dx, 1.0, wrap, f, out);
}

/// max over cells of |div f + da| (NaN if any is NaN) and max |f| per component: the plain
/// reference of the fused check in [`super::projection`].
#[cfg(test)]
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
/// out[0] on x-faces = (a[i-1] + a[i])/2, and so on: the stored form of [`face_values_row`],
/// for the tests (the solver makes them row by row where it needs them).
#[cfg(test)]
pub(crate) fn cell_to_faces(
    n: usize,
    wrap: &Wrap,
    a: &[f64],
    out: [&mut [f64]; 3],
    planes: Option<&[bool]>,
) {
    let pl = n * n;
    let [ox, oy, oz] = out;
    ox.par_chunks_mut(pl)
        .zip(oy.par_chunks_mut(pl))
        .zip(oz.par_chunks_mut(pl))
        .enumerate()
        .for_each(|(k, ((px, py), pz))| {
            if planes.is_some_and(|p| !p[k]) {
                return;
            }
            for j in 0..n {
                let r = j * n..(j + 1) * n;
                face_values_row(n, wrap, a, 0, j, k, &mut px[r.clone()]);
                face_values_row(n, wrap, a, 1, j, k, &mut py[r.clone()]);
                face_values_row(n, wrap, a, 2, j, k, &mut pz[r]);
            }
        });
}

/// The mass flux q_d = alpha_face,d u_d on every face ([`face_values_row`] row by row, no
/// stored face alpha).
pub(crate) fn mass_flux(n: usize, wrap: &Wrap, alpha: &[f64], u: [&[f64]; 3], q: [&mut [f64]; 3]) {
    let pl = n * n;
    for (d, (q, u)) in q.into_iter().zip(u).enumerate() {
        q.par_chunks_mut(pl)
            .zip(u.par_chunks(pl))
            .enumerate()
            .for_each(|(k, (qp, up))| {
                let mut a = vec![0.0; n];
                for j in 0..n {
                    face_values_row(n, wrap, alpha, d, j, k, &mut a);
                    let r = j * n..(j + 1) * n;
                    for ((q, u), a) in qp[r.clone()].iter_mut().zip(&up[r]).zip(&a) {
                        *q = a * u;
                    }
                }
            });
    }
}

/// Row (j, k) of the `d`-face values of the cell-centred `a` into `out` (n values), each the
/// mean of the two cells beside the face, (a[lower] + a[here]) / 2: the one formula of every
/// face alpha of the solver, so the passes that make them on the fly agree bit for bit.
#[inline(always)]
pub(crate) fn face_values_row(
    n: usize,
    wrap: &Wrap,
    a: &[f64],
    d: usize,
    j: usize,
    k: usize,
    out: &mut [f64],
) {
    let c0 = n * (j + n * k);
    let here = &a[c0..c0 + n];
    let out = &mut out[..n];
    match d {
        0 => {
            for (i, o) in out.iter_mut().enumerate() {
                *o = 0.5 * (a[wrap.minus[i] + c0] + here[i]);
            }
        }
        _ => {
            let lower = if d == 1 {
                n * (wrap.minus[j] + n * k)
            } else {
                n * (j + n * wrap.minus[k])
            };
            for ((o, &m), &h) in out.iter_mut().zip(&a[lower..lower + n]).zip(here) {
                *o = 0.5 * (m + h);
            }
        }
    }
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

    /// A varying alpha (0.8 +- 0.15, seeded), the mass flux q = alpha_face u and div u of `u`.
    pub fn porous_fixture(
        n: usize,
        dx: f64,
        wrap: &Wrap,
        u: &[Vec<f64>; 3],
    ) -> (Vec<Vec<f64>>, Vec<f64>) {
        let c = n * n * n;
        let alpha: Vec<f64> = noise(c, 4).iter().map(|x| 0.8 + 0.3 * x).collect();
        let mut af = [vec![0.0; c], vec![0.0; c], vec![0.0; c]];
        {
            let [a, b, d] = &mut af;
            cell_to_faces(n, wrap, &alpha, [a, b, d], None);
        }
        let q: Vec<Vec<f64>> = (0..3)
            .map(|a| u[a].iter().zip(&af[a]).map(|(x, y)| x * y).collect())
            .collect();
        let mut divu = vec![0.0; c];
        divergence(n, dx, wrap, [&u[0], &u[1], &u[2]], &mut divu);
        (q, divu)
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
        let (q, divu) = porous_fixture(n, dx, &wrap, &u);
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
