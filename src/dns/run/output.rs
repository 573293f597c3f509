//! Files a coupled run writes: timeseries.csv, result.json and VTK XML frames of the fluid
//! fields and the particles ([`super::vtk`]), each written atomically.

use super::case::{Case, adhesion_number, surface_energy};
use super::diagnostics::{measure, particle_clusters};
use super::io_err;
use super::outcome::{self, Outcome};
use super::state::{CoupledState, MeasureUsed};
use super::vtk::{self, Array, Collection};
use crate::dns::coupling::CouplingError;
use crate::dns::dem::morphology::clusters_bonds;
use crate::dns::dem::neighbour::Domain;
use crate::util::atomic::write_atomic;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One row of timeseries.csv (one fluid step after release).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Sample {
    /// Time since release, s.
    pub t: f64,
    /// t / tau_f (tau_f at release).
    pub t_over_tau_f: f64,
    /// Particles in the clump.
    pub n_c: usize,
    /// R_g / d_p of the clump (3.1).
    pub r_g_over_dp: f64,
    /// D_f of the clump (3.2)-(3.3); NaN where undefined.
    pub d_f: f64,
    /// rho <|u'|^2> over the clump's particles, Pa.
    pub surface_stress: f64,
    /// Size of the largest particle cluster.
    pub largest_cluster: usize,
    /// Domain Re_lambda.
    pub re_lambda: f64,
    /// Domain u_rms, m/s.
    pub u_rms: f64,
    /// Domain epsilon, m^2/s^3.
    pub epsilon: f64,
    /// Domain stress rho <|u'|^2> = 3 rho u_rms^2, Pa.
    pub domain_stress: f64,
    /// Granular temperature of the clump's particles (velocity about the clump mean), m^2/s^2.
    pub granular_temperature: f64,
    /// rho <|u'|^2> over the shell of cells around the clump, Pa
    /// ([`super::diagnostics::shell_stress`]); NaN where the clump is empty.
    pub shell_stress: f64,
    /// Mean slip `|u[x_p] - v_p|` of the clump's surface particles (outermost layers), m/s
    /// ([`super::diagnostics::slip_by_depth`]); NaN where none.
    pub slip_surface: f64,
    /// Mean slip `|u[x_p] - v_p|` of the clump's interior particles, m/s; NaN where none.
    pub slip_interior: f64,
}

/// The CSV header of timeseries.csv (the first eight columns are the interface).
pub const TIMESERIES_HEADER: &str = "t,t_over_tau_f,n_c,r_g_over_dp,d_f,surface_stress,largest_cluster,re_lambda,u_rms,epsilon,domain_stress,granular_temperature,shell_stress,slip_surface,slip_interior";

/// timeseries.csv text for `samples`.
pub fn timeseries_csv(samples: &[Sample]) -> String {
    let mut s = String::with_capacity(64 + samples.len() * 160);
    s.push_str(TIMESERIES_HEADER);
    s.push('\n');
    for r in samples {
        s.push_str(&format!(
            "{:e},{:e},{},{:e},{:e},{:e},{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}\n",
            r.t,
            r.t_over_tau_f,
            r.n_c,
            r.r_g_over_dp,
            r.d_f,
            r.surface_stress,
            r.largest_cluster,
            r.re_lambda,
            r.u_rms,
            r.epsilon,
            r.domain_stress,
            r.granular_temperature,
            r.shell_stress,
            r.slip_surface,
            r.slip_interior
        ));
    }
    s
}

/// The contents of result.json (key names are the calibrator's interface).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// "instantaneous" | "delayed" | "none".
    pub outcome: String,
    /// Release to first breakup, s (0 instantaneous, null none).
    pub t_br: Option<f64>,
    /// t_br / tau_f.
    pub t_br_over_tau_f: Option<f64>,
    /// -dN_c/dt from the linear fit, 1/s.
    pub breakup_rate: f64,
    /// breakup_rate * tau_p.
    pub breakup_rate_tau_p: f64,
    /// Mean domain Re_lambda after release.
    pub re_lambda: f64,
    /// Mean domain u_rms after release, m/s.
    pub u_rms: f64,
    /// Kolmogorov length from the mean epsilon, m.
    pub eta: f64,
    /// Kolmogorov time (nu/epsilon)^(1/2) from the mean epsilon, s.
    pub tau_f: f64,
    /// Particle response time rho_p d_p^2 / (18 rho nu), s.
    pub tau_p: f64,
    /// Adhesion number 2 gamma / (rho_p u_rms^2 d_p) with the mean u_rms.
    pub ad: f64,
    /// Ad d_p / eta.
    pub ad_eta: f64,
    /// Aggregate Reynolds number u_rms D / nu.
    pub re_d: f64,
    /// Number of particles.
    pub n_p: usize,
    /// Hamaker constant A, J.
    pub hamaker: f64,
    /// Wall time of the whole run (all restarts), s.
    pub wall_seconds: f64,
    /// d_p, m.
    pub particle_diameter: f64,
    /// rho_p, kg/m^3.
    pub particle_density: f64,
    /// D, m.
    pub aggregate_diameter: f64,
    /// rho, kg/m^3.
    pub fluid_density: f64,
    /// nu, m^2/s.
    pub kinematic_viscosity: f64,
    /// e.
    pub restitution: f64,
    /// Solid fraction of the initial aggregate N_p (d_p/D)^3.
    pub solid_fraction: f64,
    /// Mean granular temperature (4.6)'s Theta within the clump from release to first breakup
    /// (to the end without breakup), m^2/s^2; null if never measured.
    pub granular_temperature: Option<f64>,
    /// N_c at release.
    pub n_c0: usize,
    /// Whether the run reached `no_breakup_tau_f` (matters for "none").
    pub conclusive: bool,
    /// "alpha" or "cluster": how N_c was measured.
    pub clump_measure: String,
    /// Two-way (true) or one-way coupling.
    pub two_way: bool,
    /// Simulated time after release, s.
    pub end_time: f64,
    /// Fluid steps of the whole run.
    pub fluid_steps: u64,
    /// Particle sub-steps of the whole run.
    pub particle_substeps: u64,
    /// Wall time split, s.
    pub wall_fluid: f64,
    /// See `wall_fluid`: projection, interpolation set-up and diagnostics.
    pub wall_coupling: f64,
    /// See `wall_fluid`: DEM sub-steps including the drag evaluation at each RK stage.
    pub wall_particles: f64,
    /// The cohesion law ("gu", "hamaker", "jkr" or "none"; absent in files of earlier
    /// versions). This and the keys below are the appendix-A study's inputs, so that
    /// `gtab collect` can write its dataset from the results alone.
    #[serde(default)]
    pub cohesion: Option<String>,
    /// Spring stiffness of the contacts k = k_r / (k_r/k), N/m (null for JKR, whose elastic
    /// force comes from Young's modulus).
    #[serde(default)]
    pub stiffness: Option<f64>,
    /// Whether the fluid torque (A1) acted on the particles.
    #[serde(default)]
    pub fluid_torque: Option<bool>,
    /// The adhesion number the case asked for (`particle.adhesion_number`), or the measured
    /// `ad` when the case gave a Hamaker constant instead.
    #[serde(default)]
    pub ad_nominal: Option<f64>,
    /// The realisation's label: `protocol.realisation`, else the turbulence field's file stem
    /// and the hold ("re64_eps+hold0.5"), else the spin-up seed ("seed1+hold3").
    #[serde(default)]
    pub realisation: Option<String>,
    /// Release to the first loss of the bonded structure, / tau_f: the first sample where the
    /// largest cluster (linked at `diagnostics.link_over_dp`) has lost the share of particles
    /// of the breakup rule (`diagnostics.outcome`), null if it never does. Unlike t_br from
    /// N_c, whose alpha < 0.75 volume also shrinks when the intact aggregate deforms or
    /// dilates, this counts only particles that have left; absent in files of earlier versions.
    #[serde(default)]
    pub t_br_bonded_over_tau_f: Option<f64>,
}

/// Writes `result` to `path` as pretty JSON, atomically.
pub fn write_result(path: &Path, result: &RunResult) -> std::io::Result<()> {
    let mut s = serde_json::to_string_pretty(result).map_err(std::io::Error::other)?;
    s.push('\n');
    write_atomic(path, s.as_bytes())
}

/// Face values of a MAC field (`faces[d][idx]` on the lower d-face of cell idx) averaged to the
/// cell centres: tuple c is `(0.5 (f0[c] + f0[c + x]), 0.5 (f1[c] + f1[c + y]), 0.5 (f2[c] + f2[c + z]))`.
pub fn face_to_cell_centres(n: usize, faces: [&[f64]; 3]) -> Vec<f64> {
    let mut out = Vec::with_capacity(3 * n * n * n);
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let c = i + n * (j + n * k);
                let ip = (i + 1) % n + n * (j + n * k);
                let jp = i + n * ((j + 1) % n + n * k);
                let kp = i + n * (j + n * ((k + 1) % n));
                out.push(0.5 * (faces[0][c] + faces[0][ip]));
                out.push(0.5 * (faces[1][c] + faces[1][jp]));
                out.push(0.5 * (faces[2][c] + faces[2][kp]));
            }
        }
    }
    out
}

/// |omega| = |curl u| at the cell centres (1/s) of the MAC velocity `uvw` on the periodic `n`^3
/// grid of spacing `dx`: each component by second-order differences on the cell edges where it
/// lives (omega_x = dw/dy - dv/dz on the x-edges (i+1/2, j, k), and cyclically), averaged over
/// the four edges around the cell centre.
pub fn vorticity_magnitude(n: usize, dx: f64, uvw: [&[f64]; 3]) -> Vec<f64> {
    let at = |i: usize, j: usize, k: usize| (i % n) + n * ((j % n) + n * (k % n));
    // edge component `d` at the edge with lower corner (i, j, k) of the two other axes
    let edge = |d: usize, i: usize, j: usize, k: usize| -> f64 {
        let [u, v, w] = uvw;
        let (im, jm, km) = ((i + n - 1) % n, (j + n - 1) % n, (k + n - 1) % n);
        match d {
            // x-edge at ((i+1/2), j, k): dw/dy - dv/dz
            0 => (w[at(i, j, k)] - w[at(i, jm, k)] - v[at(i, j, k)] + v[at(i, j, km)]) / dx,
            // y-edge at (i, (j+1/2), k): du/dz - dw/dx
            1 => (u[at(i, j, k)] - u[at(i, j, km)] - w[at(i, j, k)] + w[at(im, j, k)]) / dx,
            // z-edge at (i, j, (k+1/2)): dv/dx - du/dy
            _ => (v[at(i, j, k)] - v[at(im, j, k)] - u[at(i, j, k)] + u[at(i, jm, k)]) / dx,
        }
    };
    let mut out = Vec::with_capacity(n * n * n);
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let ox = 0.25
                    * (edge(0, i, j, k)
                        + edge(0, i, j + 1, k)
                        + edge(0, i, j, k + 1)
                        + edge(0, i, j + 1, k + 1));
                let oy = 0.25
                    * (edge(1, i, j, k)
                        + edge(1, i + 1, j, k)
                        + edge(1, i, j, k + 1)
                        + edge(1, i + 1, j, k + 1));
                let oz = 0.25
                    * (edge(2, i, j, k)
                        + edge(2, i + 1, j, k)
                        + edge(2, i, j + 1, k)
                        + edge(2, i + 1, j + 1, k));
                out.push((ox * ox + oy * oy + oz * oz).sqrt());
            }
        }
    }
    out
}

/// The fluid fields of one VTK frame, on the periodic `n`^3 grid of spacing `dx` (m).
#[derive(Debug, Clone, Copy)]
pub struct FluidFrame<'a> {
    /// Cells per side.
    pub n: usize,
    /// Cell size, m.
    pub dx: f64,
    /// Velocity on the u, v, w faces, m/s.
    pub velocity: [&'a [f64]; 3],
    /// Pressure at the cell centres, Pa.
    pub pressure: &'a [f64],
    /// Fluid volume fraction at the cell centres.
    pub alpha: &'a [f64],
    /// F_inter (2.18) on the u, v, w faces, m/s^2.
    pub f_inter: [&'a [f64]; 3],
}

/// The fluid frame as a VTK ImageData file ([`super::vtk`]) at time `time` (s): cell data
/// `u` (m/s, the face velocities averaged to the cell centres), `p` (Pa), `alpha`,
/// `vorticity_magnitude` (1/s, [`vorticity_magnitude`]) and `F_inter` (m/s^2, averaged to the
/// cell centres like u).
pub fn write_fields_vti(path: &Path, time: f64, f: &FluidFrame) -> std::io::Result<()> {
    let u = face_to_cell_centres(f.n, f.velocity);
    let vort = vorticity_magnitude(f.n, f.dx, f.velocity);
    let fi = face_to_cell_centres(f.n, f.f_inter);
    let bytes = vtk::image_data(
        f.n,
        f.dx,
        time,
        &[
            Array::vector("u", &u),
            Array::scalar("p", f.pressure),
            Array::scalar("alpha", f.alpha),
            Array::scalar("vorticity_magnitude", &vort),
            Array::vector("F_inter", &fi),
        ],
    )
    .map_err(|e| std::io::Error::other(format!("{}: {e}", path.display())))?;
    write_atomic(path, &bytes)
}

/// The particles of one VTK frame.
#[derive(Debug, Clone, Copy)]
pub struct ParticleFrame<'a> {
    /// Centres, m.
    pub pos: &'a [[f64; 3]],
    /// Velocities, m/s.
    pub vel: &'a [[f64; 3]],
    /// Angular velocities, rad/s.
    pub omega: &'a [[f64; 3]],
    /// Diameters, m.
    pub diameter: &'a [f64],
    /// Cluster label of each particle (the clusters of the N_c diagnostics, linked at
    /// `diagnostics.link_over_dp`; labels in order of their lowest member).
    pub cluster_id: &'a [i32],
    /// Contacts of each particle (surface gap below 1e-3 d_p, as `gtab pack` counts them).
    pub coordination_number: &'a [i32],
    /// 1 for the particles of the clump V_c that N_c counts, else 0.
    pub in_aggregate: &'a [u8],
    /// The fluid's force on each particle (drag and resolved stress of (2.19)-(2.20), fluid
    /// torque excluded), averaged over the last fluid step: its impulse over that step / dt, N.
    pub fluid_force: &'a [[f64; 3]],
}

/// The particles as a VTK UnstructuredGrid of vertices ([`super::vtk`]) at time `time` (s),
/// with point data `velocity` (m/s), `omega` (rad/s), `diameter` (m), `cluster_id`,
/// `coordination_number`, `in_aggregate` and `fluid_force` (N).
pub fn write_particles_vtu(path: &Path, time: f64, p: &ParticleFrame) -> std::io::Result<()> {
    let v: Vec<f64> = p.vel.iter().flatten().copied().collect();
    let w: Vec<f64> = p.omega.iter().flatten().copied().collect();
    let f: Vec<f64> = p.fluid_force.iter().flatten().copied().collect();
    let int = |name, v| Array {
        name,
        components: 1,
        values: vtk::Values::I32(v),
    };
    let bytes = vtk::vertices(
        p.pos,
        time,
        &[
            Array::vector("velocity", &v),
            Array::vector("omega", &w),
            Array::scalar("diameter", p.diameter),
            int("cluster_id", p.cluster_id),
            int("coordination_number", p.coordination_number),
            Array {
                name: "in_aggregate",
                components: 1,
                values: vtk::Values::U8(p.in_aggregate),
            },
            Array::vector("fluid_force", &f),
        ],
    )
    .map_err(|e| std::io::Error::other(format!("{}: {e}", path.display())))?;
    write_atomic(path, &bytes)
}

/// The collection of a run's VTK frames, in the output folder.
pub const PVD_NAME: &str = "run.pvd";

/// Whether the sample just taken (after release) starts a VTK frame: it is the first sample at
/// or past a multiple of the frame interval ([`super::case::OutputSection::vtk_interval`], t / tau_f), or the deprecated
/// `output.vtk_every` divides the step count. Decided from the samples alone, so a restarted
/// run writes the frames an unbroken one would.
pub(super) fn vtk_frame_due(case: &Case, st: &CoupledState) -> bool {
    let every = case.output.vtk_every;
    if every > 0 && st.record.steps % every == 0 {
        return true;
    }
    let e = case.output.vtk_interval(case.protocol.end_tau_f);
    let s = &st.record.samples;
    if e <= 0.0 || s.len() < 2 {
        return false;
    }
    let (prev, now) = (s[s.len() - 2].t_over_tau_f, s[s.len() - 1].t_over_tau_f);
    (now / e).floor() > (prev / e).floor()
}

/// Writes the VTK frame of this step (fields and particles, [`write_fields_vti`] and
/// [`write_particles_vtu`]) at the time since release, and the collection with it.
pub(super) fn write_vtk(
    dir: &Path,
    case: &Case,
    st: &CoupledState,
    alpha: &[f64],
    f_inter: [&[f64]; 3],
    impulses: &[[f64; 3]],
    frames: &mut Collection,
) -> Result<(), CouplingError> {
    let k = st.record.steps;
    let t = st.fluid.time - st.record.release_time;
    let g = st.fluid.grid;
    let fname = format!("fields_{k:08}.vti");
    let fp = dir.join(&fname);
    write_fields_vti(
        &fp,
        t,
        &FluidFrame {
            n: g.n,
            dx: g.dx(),
            velocity: [&st.fluid.u, &st.fluid.v, &st.fluid.w],
            pressure: &st.fluid.p,
            alpha,
            f_inter,
        },
    )
    .map_err(|e| io_err(&fp, e))?;
    let p = &st.particles;
    // cluster ids numbered in order of each cluster's lowest particle index
    let clusters = particle_clusters(p, case.diagnostics.link_over_dp, g.l);
    let mut renumber = vec![-1i32; clusters.sizes.len()];
    let mut next = 0;
    let cluster_id: Vec<i32> = clusters
        .label
        .iter()
        .map(|&l| {
            let id = &mut renumber[l as usize];
            if *id < 0 {
                *id = next;
                next += 1;
            }
            *id
        })
        .collect();
    let mut coordination = vec![0i32; p.len()];
    for b in clusters_bonds(p, 1e-3, Domain::Periodic(g.l)) {
        coordination[b[0] as usize] += 1;
        coordination[b[1] as usize] += 1;
    }
    let mut in_aggregate = vec![0u8; p.len()];
    for i in measure(case, &st.fluid, alpha, p, st.record.measure).members {
        in_aggregate[i] = 1;
    }
    // the last step's impulses over its dt (none yet before the first step)
    let dt = st.fluid.dt_prev;
    let fluid_force: Vec<[f64; 3]> = (0..p.len())
        .map(|i| match impulses.get(i) {
            Some(j) if dt > 0.0 => [j[0] / dt, j[1] / dt, j[2] / dt],
            _ => [0.0; 3],
        })
        .collect();
    let pname = format!("particles_{k:08}.vtu");
    let pp = dir.join(&pname);
    write_particles_vtu(
        &pp,
        t,
        &ParticleFrame {
            pos: &p.pos,
            vel: &p.vel,
            omega: &p.omega,
            diameter: &p.diameter,
            cluster_id: &cluster_id,
            coordination_number: &coordination,
            in_aggregate: &in_aggregate,
            fluid_force: &fluid_force,
        },
    )
    .map_err(|e| io_err(&pp, e))?;
    frames.insert(k, 0, t, fname);
    frames.insert(k, 1, t, pname);
    let pvd = dir.join(PVD_NAME);
    frames.write(&pvd).map_err(|e| io_err(&pvd, e))
}

/// result.json of a finished run.
pub fn result_of(case: &Case, st: &CoupledState) -> RunResult {
    let s = &st.record.samples;
    let m = s.len().max(1) as f64;
    let u_rms = s.iter().map(|x| x.u_rms).sum::<f64>() / m;
    let eps = s.iter().map(|x| x.epsilon).sum::<f64>() / m;
    let re_lambda = s.iter().map(|x| x.re_lambda).sum::<f64>() / m;
    let nu = case.fluid.kinematic_viscosity;
    let eta = (nu * nu * nu / eps).powf(0.25);
    let tau_f = (nu / eps).sqrt();
    let p = &case.particle;
    let tau_p =
        crate::dns::coupling::drag::response_time(p.density, p.diameter, case.fluid.density, nu);
    let series: Vec<(f64, usize)> = s.iter().map(|x| (x.t, x.n_c)).collect();
    let o: Outcome = outcome::analyse(&series, tau_f, &case.diagnostics.outcome);
    let bonded: Vec<(f64, usize)> = s.iter().map(|x| (x.t, x.largest_cluster)).collect();
    let t_bonded = outcome::analyse(&bonded, tau_f, &case.diagnostics.outcome).t_first_drop;
    let ad = adhesion_number(st.record.hamaker, p.density, u_rms, p.diameter);
    let d_agg = case.aggregate.diameter_over_dp * p.diameter;
    let n_p = st.particles.len();
    // Theta: mean over samples from release up to the first breakup (or the end)
    let t_stop = o.t_first_drop.unwrap_or(f64::INFINITY);
    let th: Vec<f64> = s
        .iter()
        .filter(|x| x.t < t_stop)
        .map(|x| x.granular_temperature)
        .collect();
    let granular_temperature = (!th.is_empty()).then(|| th.iter().sum::<f64>() / th.len() as f64);
    RunResult {
        outcome: o.kind.as_str().into(),
        t_br: o.t_br,
        t_br_over_tau_f: o.t_br.map(|t| t / tau_f),
        breakup_rate: o.breakup_rate,
        breakup_rate_tau_p: o.breakup_rate * tau_p,
        re_lambda,
        u_rms,
        eta,
        tau_f,
        tau_p,
        ad,
        // Ad_eta = gamma/(rho_p u_rms^2 eta) = Ad d_p/(2 eta), the model's definition.
        ad_eta: crate::model::groups::adhesion_number_eta(
            surface_energy(st.record.hamaker),
            p.density,
            u_rms,
            eta,
        ),
        re_d: u_rms * d_agg / nu,
        n_p,
        hamaker: st.record.hamaker,
        wall_seconds: st.record.wall[3],
        particle_diameter: p.diameter,
        particle_density: p.density,
        aggregate_diameter: d_agg,
        fluid_density: case.fluid.density,
        kinematic_viscosity: nu,
        restitution: p.restitution,
        solid_fraction: n_p as f64 * (p.diameter / d_agg).powi(3),
        granular_temperature,
        n_c0: o.n_c0,
        conclusive: o.conclusive,
        clump_measure: match st.record.measure {
            MeasureUsed::Alpha => "alpha".into(),
            MeasureUsed::Cluster => "cluster".into(),
        },
        two_way: case.coupling.two_way,
        end_time: s.last().map_or(0.0, |x| x.t),
        fluid_steps: st.record.steps,
        particle_substeps: st.record.substeps,
        wall_fluid: st.record.wall[0],
        wall_coupling: st.record.wall[1],
        wall_particles: st.record.wall[2],
        cohesion: Some(p.cohesion.name().into()),
        // The contacts' k as the DEM resolves it (JKR's elastic force has no k).
        stiffness: (p.cohesion != crate::dns::dem::cohesion::Cohesion::Jkr)
            .then(|| p.dem_params(st.record.hamaker).ok())
            .flatten()
            .map(|d| {
                d.spring_stiffness(
                    st.particles
                        .mass
                        .iter()
                        .copied()
                        .fold(f64::INFINITY, f64::min),
                )
            }),
        fluid_torque: Some(case.coupling.fluid_torque),
        ad_nominal: Some(p.adhesion_number.unwrap_or(ad)),
        realisation: Some(realisation_label(case)),
        t_br_bonded_over_tau_f: t_bonded.map(|t| t / tau_f),
    }
}

/// The realisation label of result.json: `protocol.realisation`, else what makes the
/// realisation (the field file and the hold from it, or the spin-up seed and its hold).
fn realisation_label(case: &Case) -> String {
    if let Some(r) = &case.protocol.realisation {
        return r.clone();
    }
    match &case.turbulence.field {
        Some(f) => format!(
            "{}+hold{}",
            f.file_stem()
                .map_or_else(|| f.display().to_string(), |s| s.to_string_lossy().into()),
            case.protocol.hold_eddy_times_from_field
        ),
        None => format!(
            "seed{}+hold{}",
            case.turbulence.seed, case.protocol.hold_eddy_times
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_centred_velocity_and_vorticity_of_a_shear_wave() {
        // u = sin(2 pi y / L) on the x-faces: omega_z = -du/dy = -(2 pi / L) cos(2 pi y / L)
        let n = 32;
        let l = 2.0;
        let dx = l / n as f64;
        let kw = 2.0 * std::f64::consts::PI / l;
        let mut u = vec![0.0; n * n * n];
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    u[i + n * (j + n * k)] = (kw * (j as f64 + 0.5) * dx).sin();
                }
            }
        }
        let z = vec![0.0; n * n * n];
        let c = face_to_cell_centres(n, [&u, &z, &z]);
        assert_eq!(c.len(), 3 * n * n * n);
        // uniform in x: the average of two equal faces is the face value
        assert_eq!(c[3 * (5 + n * 7)], u[5 + n * 7]);
        let w = vorticity_magnitude(n, dx, [&u, &z, &z]);
        for j in 0..n {
            let exact = (kw * (j as f64 + 0.5) * dx).cos().abs() * kw;
            let got = w[3 + n * (j + n * 2)];
            // second order: the 2-point difference and the 2-edge mean err by ~ (k dx)^2/6
            assert!((got - exact).abs() < 0.01 * kw, "j {j}: {got} vs {exact}");
        }
        // a uniform flow has no vorticity
        let one = vec![1.0; n * n * n];
        assert!(
            vorticity_magnitude(n, dx, [&one, &one, &one])
                .iter()
                .all(|&x| x == 0.0)
        );
    }

    #[test]
    fn frames_write_vti_and_vtu_files() {
        let dir = tempfile::tempdir().unwrap();
        let n = 4;
        let a = vec![1.0; n * n * n];
        let f = dir.path().join("f.vti");
        let frame = FluidFrame {
            n,
            dx: 0.1,
            velocity: [&a, &a, &a],
            pressure: &a,
            alpha: &a,
            f_inter: [&a, &a, &a],
        };
        write_fields_vti(&f, 0.5, &frame).unwrap();
        let b = std::fs::read(&f).unwrap();
        let text = String::from_utf8_lossy(&b);
        for key in [
            "\"u\"",
            "\"p\"",
            "\"alpha\"",
            "\"vorticity_magnitude\"",
            "\"F_inter\"",
        ] {
            assert!(text.contains(key), "{key}");
        }
        let p = dir.path().join("p.vtu");
        write_particles_vtu(
            &p,
            0.5,
            &ParticleFrame {
                pos: &[[0.0, 1.0, 2.0], [3.0, 4.0, 5.0]],
                vel: &[[1.0; 3], [2.0; 3]],
                omega: &[[0.0; 3]; 2],
                diameter: &[1.0, 1.0],
                cluster_id: &[0, 1],
                coordination_number: &[0, 0],
                in_aggregate: &[1, 0],
                fluid_force: &[[0.0; 3], [1e-9; 3]],
            },
        )
        .unwrap();
        let text = String::from_utf8_lossy(&std::fs::read(&p).unwrap()).to_string();
        assert!(
            text.contains("NumberOfPoints=\"2\" NumberOfCells=\"2\""),
            "{text}"
        );
        assert!(text.contains("Name=\"fluid_force\" NumberOfComponents=\"3\""));
    }

    #[test]
    fn csv_has_the_interface_columns_first() {
        let s = timeseries_csv(&[Sample::default()]);
        assert!(s.starts_with(
            "t,t_over_tau_f,n_c,r_g_over_dp,d_f,surface_stress,largest_cluster,re_lambda"
        ));
        assert_eq!(s.lines().count(), 2);
    }
}
