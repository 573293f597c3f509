//! Initial fields: a seeded solenoidal random field with a prescribed spectrum, and the
//! Taylor-Green vortex.

use super::{FluidSolver, FluidState, Grid};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The model spectrum of the initial field, E(k) proportional to k^4 exp(-2 (k/k_p)^2)
/// (Passot & Pouquet 1987), scaled to a kinetic energy.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct InitialSpectrum {
    /// Kinetic energy k of the field (m^2/s^2).
    pub tke: f64,
    /// Peak of the spectrum in units of the lowest wavenumber 2 pi/L.
    pub peak_mode: f64,
}

impl Default for InitialSpectrum {
    fn default() -> Self {
        InitialSpectrum {
            tke: 1.0,
            peak_mode: 2.0,
        }
    }
}

/// A deterministic (ChaCha8 seeded with `seed`) random velocity field on `grid` with the model
/// spectrum `spec`, made discretely solenoidal by the solver's projection and scaled so that
/// <|u|^2>/2 = `spec.tke` exactly, with zero mean. Single threaded draws, so the same seed gives
/// the same field on any number of threads.
pub fn random_solenoidal(
    grid: &Grid,
    spec: &InitialSpectrum,
    seed: u64,
    solver: &mut FluidSolver,
) -> FluidState {
    let mut state = FluidState::at_rest(*grid);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let kp = spec.peak_mode.max(0.5);
    let mut fft = super::Fft3::new(grid.n);
    for comp in 0..3 {
        {
            let len = fft.spectral_len();
            for s in 0..len {
                let (a, b, c) = fft.mode(s);
                let m2 = (a * a + b * b + c * c) as f64;
                // Draw for every mode, so the sequence does not depend on the spectrum.
                let phase = rng.random::<f64>() * std::f64::consts::TAU;
                let r: f64 = rng.random::<f64>();
                let val = if m2 == 0.0 {
                    0.0
                } else {
                    let m = m2.sqrt();
                    // Amplitude^2 per mode ~ E(m) / (4 pi m^2); a Rayleigh modulus.
                    let e = m.powi(4) * (-2.0 * (m / kp).powi(2)).exp();
                    (e / (4.0 * std::f64::consts::PI * m2)).sqrt()
                        * (-(1.0 - r).max(1e-300).ln()).sqrt()
                };
                fft.spectrum_mut()[s] = realfft::num_complex::Complex64::from_polar(val, phase);
            }
        }
        let target = state.velocity_mut(comp);
        fft.inverse(target);
    }
    solver.project_solenoidal(&mut state);
    let nc = grid.cells() as f64;
    for a in [&mut state.u, &mut state.v, &mut state.w] {
        let mean = a.iter().sum::<f64>() / nc;
        a.iter_mut().for_each(|x| *x -= mean);
    }
    let e: f64 = [&state.u, &state.v, &state.w]
        .iter()
        .map(|a| a.iter().map(|x| x * x).sum::<f64>())
        .sum::<f64>()
        * 0.5
        / nc;
    if e > 0.0 {
        let f = (spec.tke / e).sqrt();
        for a in [&mut state.u, &mut state.v, &mut state.w] {
            a.iter_mut().for_each(|x| *x *= f);
        }
    }
    state
}

/// The Taylor-Green vortex u = U sin(x') cos(y') cos(z' c), v = -U cos(x') sin(y') cos(z' c),
/// w = 0 with x' = 2 pi x / L, sampled on the faces; `three_d` false gives the 2-D vortex
/// (no z dependence), an exact Navier-Stokes solution decaying as exp(-2 nu (2 pi/L)^2 t).
/// Discretely solenoidal on the MAC grid.
pub fn taylor_green(grid: &Grid, amplitude: f64, three_d: bool) -> FluidState {
    let mut s = FluidState::at_rest(*grid);
    let n = grid.n;
    let kx = std::f64::consts::TAU / grid.l;
    let dx = grid.dx();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let c = grid.idx(i, j, k);
                let (xf, xc) = (i as f64 * dx, (i as f64 + 0.5) * dx);
                let (yf, yc) = (j as f64 * dx, (j as f64 + 0.5) * dx);
                let zc = (k as f64 + 0.5) * dx;
                let cz = if three_d { (kx * zc).cos() } else { 1.0 };
                s.u[c] = amplitude * (kx * xf).sin() * (kx * yc).cos() * cz;
                s.v[c] = -amplitude * (kx * xc).cos() * (kx * yf).sin() * cz;
            }
        }
    }
    s
}
