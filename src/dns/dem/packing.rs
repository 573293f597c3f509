//! Centripetal packing of an aggregate (paper section 2.1) and the aggregate files.
//!
//! N_p particles are placed at random without overlap in a sphere, pulled to the centre by a
//! constant force, and collide and cohere (the DEM of this module's parent, no fluid) until a
//! single aggregate settles. What an independent DEM code needed for this to work (field notes),
//! and what this implementation does:
//!
//! * The aggregate as a whole oscillates in the central-force well and then spins, and contact
//!   damping only damps relative motion: the mean velocity and the rigid-body rotation are
//!   removed at a fixed interval while the centripetal force acts.
//! * Switching the force off at once loosens the structure: it is ramped linearly to zero over
//!   many collision times, then the aggregate relaxes freely.
//! * The force is a multiple (default 10) of the van der Waals friction limit at a contact,
//!   mu_f F_vw(contact), which packs to random close packing.
//!
//! Files: JSON ([`Aggregate`]: positions and the parameters they were made with), and plain
//! text of `x y z` per line in metres (the interchange format of other DEM codes; `#` comments
//! and blank lines are skipped).

use super::cohesion::Cohesion;
use super::cohesion::GuModel;
use super::morphology;
use super::neighbour::Domain;
use super::params::{DemError, DemParams};
use super::particles::{ParticleSet, cross, sub};
use super::solver::{DemSolver, ExternalForce};
use crate::util::progress::Progress;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Parameters of centripetal packing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PackParams {
    /// Number of particles N_p (the paper: 682 for D = 10 d_p, 5484 for D = 20 d_p).
    pub n_p: usize,
    /// Particle diameter d_p, m (paper: 20 um).
    pub d_p: f64,
    /// Particle density rho_p, kg/m^3 (paper: 2650).
    pub rho_p: f64,
    /// Hamaker constant A, J, of the Gu et al. cohesion used while packing.
    pub hamaker: f64,
    /// Seed of the random initial placement.
    pub seed: u64,
    /// Solid fraction of the initial random cloud (its radius follows).
    pub initial_solid_fraction: f64,
    /// Centripetal force over the van der Waals friction limit mu_f F_vw(contact).
    pub centripetal_force_factor: f64,
    /// Duration of the full-force phase in free-fall times sqrt(2 R_0 / a) of the initial cloud.
    pub fall_times: f64,
    /// Duration of the linear ramp of the force to zero, in collision times.
    pub ramp_collision_times: f64,
    /// Duration of the free relaxation after the ramp, in collision times.
    pub relax_collision_times: f64,
    /// Interval of the removal of mean and rigid-body motion, in collision times.
    pub removal_interval_collision_times: f64,
    /// The contact and cohesion parameters (its `cohesion` is replaced by Gu with `hamaker`).
    pub dem: DemParams,
}

impl Default for PackParams {
    fn default() -> Self {
        PackParams {
            n_p: 682,
            d_p: 20e-6,
            rho_p: 2650.0,
            hamaker: 1e-20,
            seed: 1,
            initial_solid_fraction: 0.1,
            centripetal_force_factor: 10.0,
            fall_times: 2.5,
            ramp_collision_times: 400.0,
            relax_collision_times: 200.0,
            removal_interval_collision_times: 10.0,
            dem: DemParams::default(),
        }
    }
}

impl PackParams {
    /// Checks every field (the error names it).
    pub fn validate(&self) -> Result<(), DemError> {
        let bad = |name, value, allowed| {
            Err(DemError::InvalidParameter {
                name,
                value,
                allowed,
            })
        };
        if !(2..=10_000_000).contains(&self.n_p) {
            return bad("particles", self.n_p as f64, "2 <= N_p <= 1e7");
        }
        if !(self.d_p.is_finite() && self.d_p > 0.0 && self.d_p < 1.0) {
            return bad("diameter", self.d_p, "0 < d_p < 1 m");
        }
        if !(self.rho_p.is_finite() && self.rho_p > 0.0) {
            return bad("density", self.rho_p, "rho_p > 0 kg/m^3");
        }
        super::cohesion::hamaker::check_hamaker(self.hamaker)?;
        if !(self.initial_solid_fraction > 0.0 && self.initial_solid_fraction <= 0.3) {
            return bad(
                "initial_solid_fraction",
                self.initial_solid_fraction,
                "0 < phi_0 <= 0.3",
            );
        }
        for (name, v) in [
            ("centripetal_force_factor", self.centripetal_force_factor),
            ("fall_times", self.fall_times),
            ("ramp_collision_times", self.ramp_collision_times),
            (
                "removal_interval_collision_times",
                self.removal_interval_collision_times,
            ),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, v, "> 0");
            }
        }
        if !(self.relax_collision_times.is_finite() && self.relax_collision_times >= 0.0) {
            return bad("relax_collision_times", self.relax_collision_times, ">= 0");
        }
        self.dem_params().validate()
    }

    /// The DEM parameters used while packing: `dem` with Gu cohesion of constant `hamaker`.
    pub fn dem_params(&self) -> DemParams {
        DemParams {
            cohesion: Cohesion::Gu,
            hamaker: self.hamaker,
            ..self.dem.clone()
        }
    }
}

/// The morphology of an aggregate, as `gtab pack --json` prints it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AggregateSummary {
    /// Number of particles.
    pub n_p: usize,
    /// R_g / d_p (3.1) of the largest cluster.
    pub r_g_over_dp: f64,
    /// Fractal dimension (3.2)-(3.3) of the largest cluster (NaN when undefined).
    pub d_f: f64,
    /// Solid fraction in the uniform sphere of the same R_g.
    pub solid_fraction: f64,
    /// Solid fraction of the core (centres within half the equivalent radius).
    pub core_solid_fraction: f64,
    /// Equivalent-sphere diameter 2 sqrt(5/3) R_g over d_p.
    pub aggregate_diameter_over_dp: f64,
    /// Number of clusters (particles in contact or within s_max).
    pub clusters: usize,
    /// Size of the largest cluster.
    pub largest_cluster: usize,
    /// Largest overlap over d_p.
    pub max_overlap_over_dp: f64,
    /// Mean number of contacts (gap < 1e-3 d_p) per particle.
    pub coordination_number: f64,
}

/// A packed aggregate: equal spheres' positions (centred on their centroid) and how they were made.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Aggregate {
    /// File format tag, "gtab-aggregate-1".
    pub format: String,
    /// Particle diameter, m.
    pub d_p: f64,
    /// Particle density, kg/m^3 (NaN-free; 2650 when read from an xyz file).
    pub rho_p: f64,
    /// Centre positions, m.
    pub positions: Vec<[f64; 3]>,
    /// The packing parameters (None for an aggregate read from positions only).
    pub pack: Option<PackParams>,
    /// Its morphology when it was saved.
    pub summary: Option<AggregateSummary>,
}

const FORMAT: &str = "gtab-aggregate-1";

/// The closest two centres of an aggregate may be, over d_p: a packed aggregate's contacts
/// overlap by a fraction of a percent of d_p, so 0.9 d_p (a 10 % overlap) only refuses files in
/// the wrong units or with stacked particles.
pub const MIN_CENTRE_DISTANCE_OVER_DP: f64 = 0.9;

/// How far a loaded aggregate's particle count may be from the default N_p of the case's D/d_p
/// (as a factor either way) when the case gives no `aggregate.n_p`: 4, i.e. D within a factor
/// 4^(1/3) ~ 1.6, which keeps test cubes and irregular files while refusing a D = 10 d_p file in
/// a D = 20 d_p case.
pub const MAX_DEFAULT_COUNT_RATIO: f64 = 4.0;

impl Aggregate {
    /// An aggregate from positions only.
    pub fn from_positions(positions: Vec<[f64; 3]>, d_p: f64, rho_p: f64) -> Self {
        Aggregate {
            format: FORMAT.into(),
            d_p,
            rho_p,
            positions,
            pack: None,
            summary: None,
        }
    }

    /// Reorders the particles along a Morton (Z-order) curve of d_p-sized cells, so that
    /// neighbours are close in memory (a permutation: the morphology does not change). Ties keep
    /// their order.
    pub fn sort_spatially(&mut self) {
        self.positions = morton_sorted(&self.positions, self.d_p);
    }

    /// The particles at rest.
    pub fn to_particles(&self) -> Result<ParticleSet, DemError> {
        ParticleSet::equal_spheres(self.positions.clone(), self.d_p, self.rho_p)
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Writes the JSON file atomically.
    pub fn save(&self, path: &Path) -> Result<(), DemError> {
        let text = serde_json::to_string_pretty(self).map_err(|e| DemError::File {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        crate::util::atomic::write_atomic(path, text.as_bytes()).map_err(|e| DemError::File {
            path: path.display().to_string(),
            message: e.to_string(),
        })
    }

    /// Reads a JSON aggregate, or a plain text file of `x y z` lines (m) with diameter `d_p` and
    /// density `rho_p` (those two are used for text files only). JSON is recognised by a first
    /// non-blank character `{`.
    pub fn load(path: &Path, d_p: f64, rho_p: f64) -> Result<Self, DemError> {
        let file_err = |message: String| DemError::File {
            path: path.display().to_string(),
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|e| file_err(e.to_string()))?;
        if text.trim_start().starts_with('{') {
            let agg: Aggregate =
                serde_json::from_str(&text).map_err(|e| file_err(e.to_string()))?;
            if agg.format != FORMAT {
                return Err(file_err(format!(
                    "format `{}`, expected `{FORMAT}`",
                    agg.format
                )));
            }
            if !(agg.d_p > 0.0 && agg.rho_p > 0.0) {
                return Err(file_err(format!(
                    "d_p = {:e}, rho_p = {:e} must be positive",
                    agg.d_p, agg.rho_p
                )));
            }
            return Ok(agg);
        }
        let mut positions = Vec::new();
        for (k, line) in text.lines().enumerate() {
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let fields: Vec<&str> = line
                .split(|c: char| c.is_whitespace() || c == ',')
                .filter(|s| !s.is_empty())
                .collect();
            if fields.len() != 3 {
                return Err(file_err(format!(
                    "line {}: expected 3 numbers `x y z` (m), found {} fields in `{line}`",
                    k + 1,
                    fields.len()
                )));
            }
            let mut x = [0.0; 3];
            for (c, f) in fields.iter().enumerate() {
                x[c] = f
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| {
                        file_err(format!("line {}: `{f}` is not a finite number (m)", k + 1))
                    })?;
            }
            positions.push(x);
        }
        if positions.len() < 2 {
            return Err(file_err(format!(
                "{} position(s): an aggregate needs at least 2",
                positions.len()
            )));
        }
        Ok(Aggregate::from_positions(positions, d_p, rho_p))
    }

    /// Checks that the aggregate can be run: at least 2 particles, finite centres, no two
    /// centres closer than [`MIN_CENTRE_DISTANCE_OVER_DP`] d_p (a file scaled by mistake, or
    /// particles stacked at one point where the contact force vanishes), and, with
    /// `link_over_dp`, one cluster: every particle joined to the others by centre distances of
    /// at most `link_over_dp` d_p. `name` names the source in the error.
    pub fn check(&self, name: &str, link_over_dp: Option<f64>) -> Result<(), DemError> {
        let err = |message: String| DemError::File {
            path: name.to_string(),
            message,
        };
        let n = self.positions.len();
        if n < 2 {
            return Err(err(format!(
                "{n} particle(s): an aggregate needs at least 2"
            )));
        }
        if !(self.d_p.is_finite() && self.d_p > 0.0) {
            return Err(err(format!(
                "d_p = {:e} m must be finite and > 0",
                self.d_p
            )));
        }
        if let Some(i) = self
            .positions
            .iter()
            .position(|x| x.iter().any(|c| !c.is_finite()))
        {
            return Err(err(format!(
                "particle {i} has a non-finite centre {:?}",
                self.positions[i]
            )));
        }
        let d_p = self.d_p;
        let link = link_over_dp.unwrap_or(1.0).max(1.0) * d_p;
        // Cells of side `link`: every pair within `link` is in neighbouring cells.
        let key = |x: &[f64; 3]| x.map(|c| (c / link).floor() as i64);
        let mut cells: std::collections::HashMap<[i64; 3], Vec<usize>> = Default::default();
        for (i, x) in self.positions.iter().enumerate() {
            cells.entry(key(x)).or_default().push(i);
        }
        let mut parent: Vec<usize> = (0..n).collect();
        fn root(parent: &mut [usize], mut i: usize) -> usize {
            while parent[i] != i {
                parent[i] = parent[parent[i]];
                i = parent[i];
            }
            i
        }
        let min_dist = MIN_CENTRE_DISTANCE_OVER_DP * d_p;
        for (i, x) in self.positions.iter().enumerate() {
            let k = key(x);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        let Some(list) = cells.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) else {
                            continue;
                        };
                        for &j in list.iter().filter(|&&j| j > i) {
                            let r = sub(self.positions[j], *x);
                            let dist = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
                            if dist < min_dist {
                                return Err(err(format!(
                                    "particles {i} and {j} are {:.3} d_p apart (centres): \
                                     closer than {MIN_CENTRE_DISTANCE_OVER_DP} d_p, an overlap \
                                     of {:.0} % of d_p (is the file in other units, or d_p = \
                                     {d_p:e} m wrong?)",
                                    dist / d_p,
                                    100.0 * (1.0 - dist / d_p)
                                )));
                            }
                            if dist <= link {
                                let (a, b) = (root(&mut parent, i), root(&mut parent, j));
                                parent[a] = b;
                            }
                        }
                    }
                }
            }
        }
        if let Some(l) = link_over_dp {
            let r0 = root(&mut parent, 0);
            let apart = (0..n).filter(|&i| root(&mut parent, i) != r0).count();
            if apart > 0 {
                return Err(err(format!(
                    "not one cluster: {apart} of {n} particles are not joined to particle 0 by \
                     centre distances of at most {l} d_p (diagnostics.link_over_dp); set \
                     aggregate.require_connected = false to run it anyway"
                )));
            }
        }
        Ok(())
    }

    /// Checks a loaded aggregate's size against a case that gives no particle count: the case's
    /// N_p is then the packing default of its D/d_p (`default_n_p`), which also sets the D the
    /// results report, so a file whose count differs from it by more than a factor
    /// [`MAX_DEFAULT_COUNT_RATIO`] (D by more than its cube root, about 1.6) is an error naming
    /// both, rather than a run whose reported D is not the file's. A case that gives `n_p` is
    /// checked against it exactly elsewhere.
    pub fn check_default_count(
        &self,
        name: &str,
        n_p: Option<usize>,
        default_n_p: usize,
        diameter_over_dp: f64,
    ) -> Result<(), DemError> {
        let n = self.len();
        if n_p.is_some() || n == 0 {
            return Ok(());
        }
        let ratio = n as f64 / default_n_p.max(1) as f64;
        if (1.0 / MAX_DEFAULT_COUNT_RATIO..=MAX_DEFAULT_COUNT_RATIO).contains(&ratio) {
            return Ok(());
        }
        let d_eq = morphology::equivalent_diameter(morphology::gyration_radius(&self.positions))
            / self.d_p;
        Err(DemError::File {
            path: name.to_string(),
            message: format!(
                "it holds {n} particles (equivalent diameter {d_eq:.1} d_p), but the case gives \
                 no aggregate.n_p and its aggregate.diameter_over_dp = {diameter_over_dp} \
                 implies N_p = {default_n_p}; set aggregate.n_p = {n} and \
                 aggregate.diameter_over_dp to the file's D/d_p"
            ),
        })
    }

    /// The morphology of the aggregate (open space, cohesion range s_max = d_p/4 for clusters).
    pub fn summarize(&self, s_max_over_dp: f64) -> AggregateSummary {
        let set = ParticleSet {
            pos: self.positions.clone(),
            diameter: vec![self.d_p; self.len()],
            ..ParticleSet::default()
        };
        summarize(&set, s_max_over_dp, Domain::Open)
    }
}

/// `pos` sorted along the Morton curve of cells of side `h` (stable).
pub fn morton_sorted(pos: &[[f64; 3]], h: f64) -> Vec<[f64; 3]> {
    let mut lo = [f64::INFINITY; 3];
    for x in pos {
        for k in 0..3 {
            lo[k] = lo[k].min(x[k]);
        }
    }
    let spread = |v: u64| {
        // Spread the low 21 bits of v to every third bit.
        let mut x = v & 0x1f_ffff;
        x = (x | (x << 32)) & 0x1f00000000ffff;
        x = (x | (x << 16)) & 0x1f0000ff0000ff;
        x = (x | (x << 8)) & 0x100f00f00f00f00f;
        x = (x | (x << 4)) & 0x10c30c30c30c30c3;
        (x | (x << 2)) & 0x1249249249249249
    };
    let mut keyed: Vec<(u64, usize)> = pos
        .iter()
        .enumerate()
        .map(|(i, x)| {
            let c: Vec<u64> = (0..3)
                .map(|k| ((x[k] - lo[k]) / h).floor().max(0.0) as u64)
                .collect();
            (spread(c[0]) | (spread(c[1]) << 1) | (spread(c[2]) << 2), i)
        })
        .collect();
    keyed.sort_by_key(|&(k, i)| (k, i));
    keyed.iter().map(|&(_, i)| pos[i]).collect()
}

/// The morphology of a particle set of equal spheres.
pub fn summarize(set: &ParticleSet, s_max_over_dp: f64, domain: Domain) -> AggregateSummary {
    let dp = set.diameter.first().copied().unwrap_or(1.0);
    let cl = morphology::clusters(set, s_max_over_dp, domain);
    let big = cl.positions(0);
    let rg = morphology::gyration_radius(&big);
    let d_f = morphology::fractal_dimension(big.len(), rg, dp).unwrap_or(f64::NAN);
    let contacts = morphology::clusters_bonds(set, 1e-3, domain);
    let mut overlap = 0.0f64;
    for b in &contacts {
        let dx = domain.separation(set.pos[b[0] as usize], set.pos[b[1] as usize]);
        overlap = overlap.max(dp - (dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2]).sqrt());
    }
    let r_eq = 0.5 * morphology::equivalent_diameter(rg);
    AggregateSummary {
        n_p: set.len(),
        r_g_over_dp: rg / dp,
        d_f,
        solid_fraction: morphology::solid_fraction(big.len(), rg, dp),
        core_solid_fraction: morphology::core_solid_fraction(&big, dp, 0.5 * r_eq),
        aggregate_diameter_over_dp: 2.0 * r_eq / dp,
        clusters: cl.sizes.len(),
        largest_cluster: cl.largest(),
        max_overlap_over_dp: overlap / dp,
        coordination_number: 2.0 * contacts.len() as f64 / set.len().max(1) as f64,
    }
}

/// The centripetal force of magnitude `force` (N) towards `centre`, times `scale`.
struct Centripetal {
    force: f64,
    scale: f64,
    centre: [f64; 3],
}

impl ExternalForce for Centripetal {
    fn forces(&self, particles: &ParticleSet, out: &mut [[f64; 3]]) {
        let f = self.force * self.scale;
        if f == 0.0 {
            return;
        }
        for (o, x) in out.iter_mut().zip(&particles.pos) {
            let r = sub(*x, self.centre);
            let d = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
            if d > 0.0 {
                *o = [-f * r[0] / d, -f * r[1] / d, -f * r[2] / d];
            }
        }
    }
}

/// Removes the mean velocity and the rigid-body rotation about the centre of mass.
pub fn remove_rigid_motion(set: &mut ParticleSet) {
    let n = set.len();
    let mt: f64 = set.mass.iter().sum();
    let p = set.momentum();
    let vc = [p[0] / mt, p[1] / mt, p[2] / mt];
    for v in &mut set.vel {
        for k in 0..3 {
            v[k] -= vc[k];
        }
    }
    let c = set.centre_of_mass();
    let l = set.angular_momentum(c);
    // Inertia tensor about c: sum m (|r|^2 I - r r^T) + sum I_p I.
    let mut j = [[0.0; 3]; 3];
    for i in 0..n {
        let r = sub(set.pos[i], c);
        let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
        for a in 0..3 {
            for b in 0..3 {
                j[a][b] -= set.mass[i] * r[a] * r[b];
            }
            j[a][a] += set.mass[i] * r2 + set.inertia[i];
        }
    }
    let Some(ji) = invert3(j) else {
        return;
    };
    let w = [
        ji[0][0] * l[0] + ji[0][1] * l[1] + ji[0][2] * l[2],
        ji[1][0] * l[0] + ji[1][1] * l[1] + ji[1][2] * l[2],
        ji[2][0] * l[0] + ji[2][1] * l[1] + ji[2][2] * l[2],
    ];
    for i in 0..n {
        let u = cross(w, sub(set.pos[i], c));
        for k in 0..3 {
            set.vel[i][k] -= u[k];
            set.omega[i][k] -= w[k];
        }
    }
}

fn invert3(m: [[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let c =
        |r0: usize, c0: usize, r1: usize, c1: usize| m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0];
    let cof = [
        [c(1, 1, 2, 2), -c(1, 0, 2, 2), c(1, 0, 2, 1)],
        [-c(0, 1, 2, 2), c(0, 0, 2, 2), -c(0, 0, 2, 1)],
        [c(0, 1, 1, 2), -c(0, 0, 1, 2), c(0, 0, 1, 1)],
    ];
    let det = m[0][0] * cof[0][0] + m[0][1] * cof[0][1] + m[0][2] * cof[0][2];
    if !(det.abs() > 0.0 && det.is_finite()) {
        return None;
    }
    let mut inv = [[0.0; 3]; 3];
    for a in 0..3 {
        for b in 0..3 {
            inv[a][b] = cof[b][a] / det;
        }
    }
    Some(inv)
}

/// Random non-overlapping placement of `n` spheres of diameter `d` in a sphere of radius `r0`
/// centred at the origin (rejection sampling against a uniform grid of candidate neighbours).
pub fn random_cloud(n: usize, d: f64, r0: f64, seed: u64) -> Result<Vec<[f64; 3]>, DemError> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let rc = r0 - 0.5 * d;
    if rc <= 0.0 {
        return Err(DemError::InvalidParameter {
            name: "initial_solid_fraction",
            value: r0,
            allowed: "a cloud larger than one particle",
        });
    }
    let m = ((2.0 * rc / d).floor() as usize).clamp(1, 2048);
    let h = 2.0 * rc / m as f64;
    let mut grid: std::collections::HashMap<[i64; 3], Vec<u32>> = std::collections::HashMap::new();
    let cell = |x: &[f64; 3]| {
        [
            (x[0] / h).floor() as i64,
            (x[1] / h).floor() as i64,
            (x[2] / h).floor() as i64,
        ]
    };
    let reach = (d / h).ceil() as i64;
    let mut pos: Vec<[f64; 3]> = Vec::with_capacity(n);
    let mut tries: u64 = 0;
    while pos.len() < n {
        tries += 1;
        if tries > 1000 * n as u64 + 100_000 {
            return Err(DemError::InvalidParameter {
                name: "initial_solid_fraction",
                value: n as f64 * (d / (2.0 * r0)).powi(3),
                allowed: "a cloud loose enough for random placement (try <= 0.2)",
            });
        }
        let x = [
            (2.0 * rng.random::<f64>() - 1.0) * rc,
            (2.0 * rng.random::<f64>() - 1.0) * rc,
            (2.0 * rng.random::<f64>() - 1.0) * rc,
        ];
        if x[0] * x[0] + x[1] * x[1] + x[2] * x[2] > rc * rc {
            continue;
        }
        let c = cell(&x);
        let mut free = true;
        'search: for a in -reach..=reach {
            for b in -reach..=reach {
                for e in -reach..=reach {
                    if let Some(list) = grid.get(&[c[0] + a, c[1] + b, c[2] + e]) {
                        for &j in list {
                            let y = pos[j as usize];
                            let r2 = (x[0] - y[0]).powi(2)
                                + (x[1] - y[1]).powi(2)
                                + (x[2] - y[2]).powi(2);
                            if r2 < d * d * 1.0001 {
                                free = false;
                                break 'search;
                            }
                        }
                    }
                }
            }
        }
        if free {
            grid.entry(c).or_default().push(pos.len() as u32);
            pos.push(x);
        }
    }
    Ok(pos)
}

/// Makes an aggregate by centripetal packing; deterministic for a seed, and independent of the
/// number of threads. Progress is reported in seconds of simulated time.
pub fn pack(params: &PackParams, progress: &mut dyn Progress) -> Result<Aggregate, DemError> {
    match pack_resumable(params, progress, None, None)? {
        Some(a) => Ok(a),
        None => unreachable!("pack_resumable without a stop time always finishes"),
    }
}

/// The state of an unfinished packing, written atomically to the checkpoint file.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct PackCheckpoint {
    format: String,
    params: PackParams,
    time: f64,
    particles: ParticleSet,
}

const CHECKPOINT_FORMAT: &str = "gtab-pack-checkpoint-1";

/// Centripetal packing with a checkpoint: when `checkpoint` is given, the full particle state
/// and the simulated time are written to it atomically every 2 % of the schedule, and a run
/// whose checkpoint exists with the same parameters resumes from it (the neighbour list is
/// rebuilt, so a resumed run agrees with an uninterrupted one to round-off, not bit for bit).
/// With `stop_at` (s of simulated time) the run stops there after writing the checkpoint and
/// returns None. The checkpoint is removed when the aggregate is finished.
pub fn pack_resumable(
    params: &PackParams,
    progress: &mut dyn Progress,
    checkpoint: Option<&Path>,
    stop_at: Option<f64>,
) -> Result<Option<Aggregate>, DemError> {
    params.validate()?;
    let dem = params.dem_params();
    let d = params.d_p;
    let r0 = 0.5 * d * (params.n_p as f64 / params.initial_solid_fraction).cbrt();
    let file_err = |path: &Path, message: String| DemError::File {
        path: path.display().to_string(),
        message,
    };
    let mut resumed: Option<PackCheckpoint> = None;
    if let Some(path) = checkpoint
        && path.exists()
    {
        let text = std::fs::read_to_string(path).map_err(|e| file_err(path, e.to_string()))?;
        let ck: PackCheckpoint =
            serde_json::from_str(&text).map_err(|e| file_err(path, e.to_string()))?;
        if ck.format != CHECKPOINT_FORMAT || ck.params != *params {
            return Err(file_err(
                path,
                "a checkpoint of a packing with other parameters: remove it or use the same arguments".into(),
            ));
        }
        resumed = Some(ck);
    }
    let (mut set, mut t) = match resumed {
        Some(ck) => (ck.particles, ck.time),
        None => {
            let pos = random_cloud(params.n_p, d, r0, params.seed)?;
            (ParticleSet::equal_spheres(pos, d, params.rho_p)?, 0.0)
        }
    };
    set.validate()?;
    let mut solver = DemSolver::new(dem.clone(), &set, None)?;
    let k = solver.law().stiffness;
    let gu = GuModel::solve(
        params.hamaker,
        d,
        k,
        dem.real_stiffness,
        dem.s_min,
        dem.s_max_over_dp,
    )?;
    let force = params.centripetal_force_factor * dem.friction.max(0.1) * gu.saturated_force;
    let accel = force / set.mass[0];
    let t_fall = (2.0 * r0 / accel).sqrt();
    let tau = solver.collision_time();
    let interval = params.removal_interval_collision_times * tau;
    let t_full = params.fall_times * t_fall;
    let t_ramp = params.ramp_collision_times * tau;
    let t_relax = params.relax_collision_times * tau;
    let total = t_full + t_ramp + t_relax;
    progress.set_total(total);
    let mut ext = Centripetal {
        force,
        scale: 1.0,
        centre: [0.0; 3],
    };
    let mut last_report = t;
    let mut last_checkpoint = t;
    let write_checkpoint = |set: &ParticleSet, t: f64| -> Result<(), DemError> {
        if let Some(path) = checkpoint {
            let ck = PackCheckpoint {
                format: CHECKPOINT_FORMAT.into(),
                params: params.clone(),
                time: t,
                particles: set.clone(),
            };
            let text = serde_json::to_string(&ck).map_err(|e| file_err(path, e.to_string()))?;
            crate::util::atomic::write_atomic(path, text.as_bytes())
                .map_err(|e| file_err(path, e.to_string()))?;
        }
        Ok(())
    };
    while t < total {
        let dt = interval.min(total - t);
        let phase = if t < t_full {
            ext.scale = 1.0;
            "packing"
        } else if t < t_full + t_ramp {
            ext.scale = 1.0 - (t + 0.5 * dt - t_full) / t_ramp;
            "ramping"
        } else {
            ext.scale = 0.0;
            "relaxing"
        };
        solver.advance(&mut set, dt, &ext)?;
        if t < t_full + t_ramp {
            remove_rigid_motion(&mut set);
        }
        t += dt;
        if t - last_report >= 0.002 * total || t >= total {
            progress.update(t, phase);
            last_report = t;
        }
        if let Some(stop) = stop_at
            && t >= stop
            && t < total
        {
            write_checkpoint(&set, t)?;
            return Ok(None);
        }
        if t - last_checkpoint >= 0.02 * total && t < total {
            write_checkpoint(&set, t)?;
            last_checkpoint = t;
        }
    }
    progress.finish();
    // Centre on the centroid.
    let c = set.centre_of_mass();
    let positions: Vec<[f64; 3]> = set.pos.iter().map(|x| sub(*x, c)).collect();
    let mut agg = Aggregate {
        format: FORMAT.into(),
        d_p: d,
        rho_p: params.rho_p,
        positions,
        pack: Some(params.clone()),
        summary: None,
    };
    agg.sort_spatially();
    agg.summary = Some(agg.summarize(dem.s_max_over_dp));
    if let Some(path) = checkpoint
        && path.exists()
    {
        std::fs::remove_file(path).map_err(|e| file_err(path, e.to_string()))?;
    }
    Ok(Some(agg))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morton_order_is_a_permutation_that_groups_neighbours() {
        let pos: Vec<[f64; 3]> = (0..64)
            .map(|i| [(i % 4) as f64, ((i / 4) % 4) as f64, (i / 16) as f64])
            .rev()
            .collect();
        let sorted = morton_sorted(&pos, 1.0);
        let mut a: Vec<_> = pos.iter().map(|x| x.map(|c| c as i64)).collect();
        let mut b: Vec<_> = sorted.iter().map(|x| x.map(|c| c as i64)).collect();
        a.sort();
        b.sort();
        assert_eq!(a, b);
        // Z-order: the first 8 are the 2 x 2 x 2 corner block.
        assert!(sorted[..8].iter().all(|x| x.iter().all(|&c| c < 2.0)));
        assert_eq!(sorted[1], [1.0, 0.0, 0.0]);
        assert_eq!(sorted[2], [0.0, 1.0, 0.0]);
    }

    #[test]
    fn rigid_motion_removal_zeroes_momentum_and_spin() {
        let mut set = ParticleSet::equal_spheres(
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.5]],
            0.5,
            1.0,
        )
        .unwrap();
        set.vel = vec![[1.0, 2.0, 0.0], [0.0, -1.0, 3.0], [0.5, 0.5, 0.5]];
        set.omega = vec![[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0]];
        remove_rigid_motion(&mut set);
        let p = set.momentum();
        let l = set.angular_momentum(set.centre_of_mass());
        assert!(p.iter().all(|c| c.abs() < 1e-14), "{p:?}");
        assert!(l.iter().all(|c| c.abs() < 1e-14), "{l:?}");
    }

    #[test]
    fn xyz_files_parse_and_report_bad_lines() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.xyz");
        std::fs::write(&p, "# comment\n0 0 0\n1e-5, 2e-5, 3e-5\n\n").unwrap();
        let a = Aggregate::load(&p, 20e-6, 2650.0).unwrap();
        assert_eq!(a.positions, vec![[0.0; 3], [1e-5, 2e-5, 3e-5]]);
        std::fs::write(&p, "0 0 0\n1 2\n").unwrap();
        let msg = Aggregate::load(&p, 20e-6, 2650.0).unwrap_err().to_string();
        assert!(
            msg.contains("line 2") && msg.contains("expected 3 numbers"),
            "{msg}"
        );
        std::fs::write(&p, "0 0 x\n").unwrap();
        let msg = Aggregate::load(&p, 20e-6, 2650.0).unwrap_err().to_string();
        assert!(msg.contains("line 1") && msg.contains("`x`"), "{msg}");
        // JSON round trip.
        let j = dir.path().join("a.json");
        a.save(&j).unwrap();
        assert_eq!(Aggregate::load(&j, 1.0, 1.0).unwrap(), a);
    }

    #[test]
    fn random_cloud_has_no_overlap() {
        let d = 1.0;
        let pos = random_cloud(500, d, 0.5 * (500.0f64 / 0.2).cbrt(), 3).unwrap();
        for i in 0..pos.len() {
            assert!(
                pos[i].iter().map(|c| c * c).sum::<f64>().sqrt()
                    <= 0.5 * (2500.0f64).cbrt() - 0.5 + 1e-12
            );
            for j in i + 1..pos.len() {
                let r2: f64 = (0..3).map(|k| (pos[i][k] - pos[j][k]).powi(2)).sum();
                assert!(r2 >= d * d);
            }
        }
    }
}
