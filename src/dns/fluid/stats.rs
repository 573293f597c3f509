//! Turbulence statistics of the gas phase and the 3-D energy spectrum.
//!
//! Definitions (paper section 2.1): k = <|u|^2>/2 over the faces, u_rms = sqrt(2k/3),
//! epsilon = the exact discrete viscous dissipation nu <grad_h u : grad_h u> + (nu/3) <(div_h u)^2>
//! (equal to -<u . div_h tau> by summation by parts, and to 2 nu <S:S> for solenoidal fields),
//! eta = (nu^3/eps)^{1/4}, lambda = sqrt(15 nu/eps) u_rms, Re_lambda = u_rms lambda / nu,
//! tau_f = sqrt(nu/eps) (the paper's fluid time scale, section 2.5), the integral length
//! L_int = pi/(2 u_rms^2) int E(k)/k dk, k_max = pi/dx.

use super::fft::Fft3;
use super::grid::{Grid, Wrap};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Single-point statistics of the flow.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct FlowStats {
    /// Turbulent kinetic energy k (m^2/s^2).
    pub tke: f64,
    /// u_rms = sqrt(2k/3) (m/s).
    pub u_rms: f64,
    /// Dissipation rate (m^2/s^3).
    pub epsilon: f64,
    /// Kolmogorov length (m).
    pub eta: f64,
    /// Taylor microscale (m).
    pub lambda: f64,
    /// Taylor-microscale Reynolds number.
    pub re_lambda: f64,
    /// Kolmogorov time sqrt(nu/eps) (s).
    pub tau_f: f64,
    /// Integral length from the spectrum (m).
    pub integral_length: f64,
    /// k_max eta with k_max = pi/dx.
    pub k_max_eta: f64,
    /// Max over cells of |div(alpha u)| (1/s) (without the d alpha/dt of the last step).
    pub divergence_max: f64,
}

impl FlowStats {
    /// The derived quantities from k, epsilon and the grid.
    pub fn from_k_epsilon(grid: &Grid, nu: f64, tke: f64, epsilon: f64) -> Self {
        let u_rms = (2.0 * tke / 3.0).sqrt();
        let eta = (nu * nu * nu / epsilon).powf(0.25);
        let lambda = (15.0 * nu / epsilon).sqrt() * u_rms;
        FlowStats {
            tke,
            u_rms,
            epsilon,
            eta,
            lambda,
            re_lambda: u_rms * lambda / nu,
            tau_f: (nu / epsilon).sqrt(),
            integral_length: 0.0,
            k_max_eta: grid.k_max() * eta,
            divergence_max: 0.0,
        }
    }
}

/// Gradient sums of one pass: (sum |u|^2, sum |grad u|^2, sum (div u)^2, max |div q|).
pub(crate) fn gradient_sums(
    grid: &Grid,
    wrap: &Wrap,
    u: [&[f64]; 3],
    q: [&[f64]; 3],
) -> (f64, f64, f64, f64) {
    let n = grid.n;
    let pl = n * n;
    let idx = 1.0 / grid.dx();
    let [a, b, c] = u;
    let [qa, qb, qc] = q;
    let per_plane: Vec<[f64; 4]> = (0..n)
        .into_par_iter()
        .map(|k| {
            let k0 = k * pl;
            let kp = wrap.plus[k] * pl;
            let km = wrap.minus[k] * pl;
            let mut s = [0.0; 4];
            for j in 0..n {
                let j0 = j * n;
                let jp = wrap.plus[j] * n;
                let jm = wrap.minus[j] * n;
                let (mut s0, mut s1, mut s2) = (0.0, 0.0, 0.0);
                for i in 0..n {
                    let x = i + j0 + k0;
                    let xp = wrap.plus[i] + j0 + k0;
                    let xm = wrap.minus[i] + j0 + k0;
                    let yp = i + jp + k0;
                    let ym = i + jm + k0;
                    let zp = i + j0 + kp;
                    let zm = i + j0 + km;
                    s0 += a[x] * a[x] + b[x] * b[x] + c[x] * c[x];
                    let dudx = a[xp] - a[x];
                    let dvdy = b[yp] - b[x];
                    let dwdz = c[zp] - c[x];
                    let dudy = a[x] - a[ym];
                    let dudz = a[x] - a[zm];
                    let dvdx = b[x] - b[xm];
                    let dvdz = b[x] - b[zm];
                    let dwdx = c[x] - c[xm];
                    let dwdy = c[x] - c[ym];
                    s1 += dudx * dudx
                        + dvdy * dvdy
                        + dwdz * dwdz
                        + dudy * dudy
                        + dudz * dudz
                        + dvdx * dvdx
                        + dvdz * dvdz
                        + dwdx * dwdx
                        + dwdy * dwdy;
                    let d = dudx + dvdy + dwdz;
                    s2 += d * d;
                    let dq = (qa[xp] - qa[x] + qb[yp] - qb[x] + qc[zp] - qc[x]).abs();
                    if dq > s[3] || dq.is_nan() {
                        s[3] = dq;
                    }
                }
                s[0] += s0;
                s[1] += s1;
                s[2] += s2;
            }
            s
        })
        .collect();
    let mut t = (0.0, 0.0, 0.0, 0.0);
    for s in &per_plane {
        t.0 += s[0];
        t.1 += s[1] * idx * idx;
        t.2 += s[2] * idx * idx;
        if s[3] * idx > t.3 || s[3].is_nan() {
            t.3 = s[3] * idx;
        }
    }
    t
}

/// Adds the shell energies of one velocity component to `shells` (index = rounded |m|):
/// E_shell += weight |F|^2 / (2 N^6), the mean mode excluded.
pub(crate) fn add_component_spectrum(fft: &mut Fft3, comp: &[f64], shells: &mut [f64]) {
    fft.forward(comp);
    let n = fft.n();
    let n6 = ((n * n * n) as f64).powi(2);
    for s in 0..fft.spectral_len() {
        let (a, b, c) = fft.mode(s);
        if a == 0 && b == 0 && c == 0 {
            continue;
        }
        let m = (((a * a + b * b + c * c) as f64).sqrt()).round() as usize;
        if m < shells.len() {
            shells[m] += 0.5 * fft.weight(s) * fft.spectrum()[s].norm_sqr() / n6;
        }
    }
}

/// The 3-D energy spectrum (k in rad/m, E(k) in m^3/s^2) of shells m = 1, 2, ... of width
/// dk = 2 pi / L, so that sum E(k) dk equals k minus the energy of the mean flow.
pub(crate) fn energy_spectrum(fft: &mut Fft3, grid: &Grid, u: [&[f64]; 3]) -> Vec<(f64, f64)> {
    let n = grid.n;
    let nshell = ((3.0f64).sqrt() * (n / 2) as f64).ceil() as usize + 2;
    let mut shells = vec![0.0; nshell];
    for c in u {
        add_component_spectrum(fft, c, &mut shells);
    }
    let dk = 2.0 * std::f64::consts::PI / grid.l;
    // Drop empty trailing shells.
    let last = shells.iter().rposition(|e| *e > 0.0).unwrap_or(0);
    (1..=last.max(1))
        .map(|m| (m as f64 * dk, shells[m] / dk))
        .collect()
}

/// Integral length pi/(2 u_rms^2) sum E(k)/k dk of a spectrum.
pub(crate) fn integral_length(spectrum: &[(f64, f64)], u_rms: f64) -> f64 {
    if spectrum.len() < 2 || u_rms <= 0.0 {
        return 0.0;
    }
    let dk = spectrum[0].0;
    let s: f64 = spectrum.iter().map(|(k, e)| e / k * dk).sum();
    std::f64::consts::PI / (2.0 * u_rms * u_rms) * s
}
