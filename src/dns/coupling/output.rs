//! Files a coupled run writes: timeseries.csv, result.json and VTK (legacy binary) snapshots of
//! the particles and of the alpha and velocity fields, each written atomically.

use crate::util::atomic::write_atomic;
use serde::{Deserialize, Serialize};
use std::path::Path;
use vtkio::model::{
    Attribute, Attributes, ByteOrder, DataSet, Extent, ImageDataPiece, Piece, PolyDataPiece,
    Version, VertexNumbers, Vtk,
};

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
    /// Mean slip |u[x_p] - v_p| of the clump's surface particles (outermost layers), m/s
    /// ([`super::diagnostics::slip_by_depth`]); NaN where none.
    pub slip_surface: f64,
    /// Mean slip |u[x_p] - v_p| of the clump's interior particles, m/s; NaN where none.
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
}

/// Writes `result` to `path` as pretty JSON, atomically.
pub fn write_result(path: &Path, result: &RunResult) -> std::io::Result<()> {
    let mut s = serde_json::to_string_pretty(result).map_err(std::io::Error::other)?;
    s.push('\n');
    write_atomic(path, s.as_bytes())
}

fn export(vtk: Vtk, path: &Path) -> std::io::Result<()> {
    let mut bytes = Vec::new();
    vtk.write_legacy(&mut bytes)
        .map_err(|e| std::io::Error::other(format!("{}: {e:?}", path.display())))?;
    write_atomic(path, &bytes)
}

/// Particles as VTK legacy binary POLYDATA vertices with point data `velocity` (m/s) and
/// `diameter` (m).
pub fn write_particles_vtk(
    path: &Path,
    pos: &[[f64; 3]],
    vel: &[[f64; 3]],
    diameter: &[f64],
) -> std::io::Result<()> {
    let np = pos.len() as u32;
    let points: Vec<f64> = pos.iter().flatten().copied().collect();
    let v: Vec<f64> = vel.iter().flatten().copied().collect();
    let mut verts = Vec::with_capacity(2 * pos.len());
    for i in 0..np {
        verts.push(1);
        verts.push(i);
    }
    let piece = PolyDataPiece {
        points: points.into(),
        verts: Some(VertexNumbers::Legacy {
            num_cells: np,
            vertices: verts,
        }),
        data: Attributes {
            point: vec![
                Attribute::vectors("velocity").with_data(v),
                Attribute::scalars("diameter", 1).with_data(diameter.to_vec()),
            ],
            cell: vec![],
        },
        ..Default::default()
    };
    export(
        Vtk {
            version: Version::new((3, 0)),
            title: "gtab particles".into(),
            byte_order: ByteOrder::BigEndian,
            data: DataSet::inline(piece),
            file_path: None,
        },
        path,
    )
}

/// The fields as VTK legacy binary STRUCTURED_POINTS: an `n`^3 lattice of points at the cell
/// centres (origin dx/2, spacing dx) with point data `alpha` and `velocity` (face velocities
/// averaged to the cell centres). Point rather than cell data because vtkio 0.6 writes a zero
/// CELL_DATA count for STRUCTURED_POINTS.
pub fn write_fields_vtk(
    path: &Path,
    n: usize,
    dx: f64,
    alpha: &[f64],
    uvw: [&[f64]; 3],
) -> std::io::Result<()> {
    let mut vel = Vec::with_capacity(3 * n * n * n);
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let c = i + n * (j + n * k);
                let ip = (i + 1) % n + n * (j + n * k);
                let jp = i + n * ((j + 1) % n + n * k);
                let kp = i + n * (j + n * ((k + 1) % n));
                vel.push(0.5 * (uvw[0][c] + uvw[0][ip]));
                vel.push(0.5 * (uvw[1][c] + uvw[1][jp]));
                vel.push(0.5 * (uvw[2][c] + uvw[2][kp]));
            }
        }
    }
    let dims = [n as u32; 3];
    let piece = ImageDataPiece {
        extent: Extent::Dims(dims),
        data: Attributes {
            point: vec![
                Attribute::scalars("alpha", 1).with_data(alpha.to_vec()),
                Attribute::vectors("velocity").with_data(vel),
            ],
            cell: vec![],
        },
    };
    export(
        Vtk {
            version: Version::new((3, 0)),
            title: "gtab fields".into(),
            byte_order: ByteOrder::BigEndian,
            data: DataSet::ImageData {
                extent: Extent::Dims(dims),
                origin: [(0.5 * dx) as f32; 3],
                spacing: [dx as f32; 3],
                meta: None,
                pieces: vec![Piece::Inline(Box::new(piece))],
            },
            file_path: None,
        },
        path,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vtk_files_have_legacy_headers_and_sizes() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("p.vtk");
        write_particles_vtk(
            &p,
            &[[0.0, 1.0, 2.0], [3.0, 4.0, 5.0]],
            &[[1.0; 3], [2.0; 3]],
            &[1.0, 1.0],
        )
        .unwrap();
        let b = std::fs::read(&p).unwrap();
        let head = String::from_utf8_lossy(&b[..60]);
        assert!(head.starts_with("# vtk DataFile Version"), "{head}");
        assert!(String::from_utf8_lossy(&b).contains("BINARY"));
        let f = dir.path().join("f.vtk");
        let n = 4;
        let a = vec![1.0; n * n * n];
        write_fields_vtk(&f, n, 0.1, &a, [&a, &a, &a]).unwrap();
        let b = std::fs::read(&f).unwrap();
        let text = String::from_utf8_lossy(&b);
        assert!(
            text.contains("STRUCTURED_POINTS") && text.contains("POINT_DATA 64"),
            "{}",
            text.chars().take(400).collect::<String>()
        );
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
