//! The `gtab._gtab` extension module: the G-TAB model (Yao & Capecelatro, JFM 911 A10, 2021)
//! for Python. The Python package `gtab` re-exports it with type hints (`gtab/__init__.pyi`).
//!
//! Cases are given by keyword with the names of `gtab predict`'s flags (`particle_diameter`,
//! `hamaker`, `k`, `epsilon`, ...); keywords not given keep the paper's Re_lambda = 64,
//! D = 20 d_p, A = 8e-19 J case (or the case file's values), exactly as the flags do.

use gtab::model::case_file::{CaseFile, TurbulenceTable};
use gtab::model::{
    Aggregate, Case, Coefficients as ModelCoefficients, ModelError, ParcelState, Particle,
    Prediction, Regime, paper_turbulence, try_predict,
};
use numpy::{IntoPyArray, PyReadonlyArray1};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use std::path::PathBuf;

/// The case fields a keyword can set, in the order `gtab predict` applies its flags.
const FIELDS: [&str; 16] = [
    "particle_diameter",
    "particle_density",
    "hamaker",
    "restitution",
    "youngs_modulus",
    "aggregate_diameter",
    "solid_fraction",
    "max_solid_fraction",
    "particles",
    "fluid_density",
    "kinematic_viscosity",
    "u_rms",
    "eta",
    "k",
    "epsilon",
    "re_lambda",
];

/// The case-file key of each of [`FIELDS`].
fn key_of(field: &str) -> &'static str {
    match field {
        "particle_diameter" => "particle.diameter",
        "particle_density" => "particle.density",
        "hamaker" => "particle.hamaker",
        "restitution" => "particle.restitution",
        "youngs_modulus" => "particle.youngs_modulus",
        "aggregate_diameter" => "aggregate.diameter",
        "solid_fraction" => "aggregate.solid_fraction",
        "max_solid_fraction" => "aggregate.max_solid_fraction",
        "particles" => "aggregate.particles",
        "fluid_density" => "fluid.density",
        "kinematic_viscosity" => "fluid.kinematic_viscosity",
        "u_rms" => "turbulence.u_rms",
        "eta" => "turbulence.eta",
        "k" => "turbulence.k",
        "epsilon" => "turbulence.epsilon",
        _ => "turbulence.re_lambda",
    }
}

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A case under construction: the case file (or the paper's case) with keyword overrides, as
/// `gtab predict` builds it from `--input` and its flags.
#[derive(Clone)]
struct Draft {
    file: CaseFile,
    overridden: Vec<&'static str>,
}

impl Draft {
    fn paper() -> Self {
        let t = paper_turbulence(64.0).expect("the paper's Re_lambda = 64");
        Draft {
            file: CaseFile {
                particle: Particle {
                    diameter: 20e-6,
                    density: 2650.0,
                    hamaker: 8e-19,
                    restitution: 0.9,
                    youngs_modulus: None,
                },
                aggregate: Aggregate {
                    diameter: 400e-6,
                    solid_fraction: Some(0.6),
                    max_solid_fraction: None,
                    particles: Some(5484.0),
                },
                fluid: Default::default(),
                turbulence: TurbulenceTable {
                    u_rms: Some(t.u_rms),
                    eta: Some(t.eta),
                    ..Default::default()
                },
                coefficients: None,
                options: None,
                source: None,
            },
            overridden: Vec::new(),
        }
    }

    fn from_file(path: Option<PathBuf>) -> PyResult<Self> {
        match path {
            None => Ok(Draft::paper()),
            Some(p) => Ok(Draft {
                file: CaseFile::load(&p).map_err(value_error)?,
                overridden: Vec::new(),
            }),
        }
    }

    /// Sets one field; a turbulence value replaces the other forms of turbulence input.
    fn set(&mut self, name: &str, v: f64) {
        let key = key_of(name);
        if !self.overridden.contains(&key) {
            self.overridden.push(key);
        }
        let f = &mut self.file;
        let t = &mut f.turbulence;
        match name {
            "particle_diameter" => f.particle.diameter = v,
            "particle_density" => f.particle.density = v,
            "hamaker" => f.particle.hamaker = v,
            "restitution" => f.particle.restitution = v,
            "youngs_modulus" => f.particle.youngs_modulus = Some(v),
            "aggregate_diameter" => f.aggregate.diameter = v,
            "solid_fraction" => f.aggregate.solid_fraction = Some(v),
            "max_solid_fraction" => f.aggregate.max_solid_fraction = Some(v),
            "particles" => f.aggregate.particles = Some(v),
            "fluid_density" => f.fluid.density = v,
            "kinematic_viscosity" => f.fluid.kinematic_viscosity = v,
            "u_rms" => {
                *t = TurbulenceTable {
                    u_rms: Some(v),
                    eta: t.eta,
                    ..Default::default()
                }
            }
            "eta" => {
                t.eta = Some(v);
                t.k = None;
                t.epsilon = None;
            }
            "k" => {
                *t = TurbulenceTable {
                    k: Some(v),
                    epsilon: t.epsilon,
                    ..Default::default()
                }
            }
            "epsilon" => {
                *t = TurbulenceTable {
                    k: t.k,
                    epsilon: Some(v),
                    ..Default::default()
                }
            }
            _ => {
                *t = TurbulenceTable {
                    re_lambda: Some(v),
                    eta: t.eta,
                    ..Default::default()
                }
            }
        }
    }

    /// The case and the file's coefficients; an error of a value from the file gives its line.
    fn resolve(&self) -> Result<(Case, ModelCoefficients), ModelError> {
        self.file.resolve_unlocated().map_err(|e| match e.field() {
            Some(f) if self.overridden.contains(&f) => e,
            _ => self.file.locate_error(e),
        })
    }
}

/// The keywords as (field, value) pairs in [`FIELDS`] order; an unknown keyword is a
/// TypeError naming the allowed ones.
fn fields_of<'py>(
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Vec<(&'static str, Bound<'py, PyAny>)>> {
    let mut out = Vec::new();
    let Some(kwargs) = kwargs else {
        return Ok(out);
    };
    for (k, _) in kwargs.iter() {
        let k: String = k.extract()?;
        if !FIELDS.contains(&k.as_str()) {
            return Err(PyTypeError::new_err(format!(
                "unknown case field `{k}`; the fields are: {}",
                FIELDS.join(", ")
            )));
        }
    }
    for f in FIELDS {
        if let Some(v) = kwargs.get_item(f)? {
            out.push((f, v));
        }
    }
    Ok(out)
}

fn scalar(name: &str, v: &Bound<'_, PyAny>) -> PyResult<f64> {
    v.extract::<f64>()
        .map_err(|_| PyTypeError::new_err(format!("`{name}` must be a number (SI units)")))
}

/// The coefficients argument: None (the case file's, else the paper's), a `Coefficients`, or
/// the path of a TOML file.
fn coefficients_arg(
    c: Option<&Bound<'_, PyAny>>,
    from_case: ModelCoefficients,
) -> PyResult<ModelCoefficients> {
    match c {
        None => Ok(from_case),
        Some(c) if c.is_none() => Ok(from_case),
        Some(c) => {
            if let Ok(c) = c.extract::<PyRef<'_, Coefficients>>() {
                return Ok(c.inner);
            }
            if let Ok(p) = c.extract::<PathBuf>() {
                return ModelCoefficients::load(&p).map_err(value_error);
            }
            Err(PyTypeError::new_err(
                "`coefficients` must be None, a gtab.Coefficients or the path of a TOML file",
            ))
        }
    }
}

fn finite_or_none(v: Option<f64>) -> Option<f64> {
    v.filter(|x| x.is_finite())
}

/// The dict of one prediction: the keys and values of `gtab predict --json` (None where the
/// JSON has null: t_br and the times of no breakup).
fn prediction_dict<'py>(
    py: Python<'py>,
    case: &Case,
    c: &ModelCoefficients,
    p: &Prediction,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let g = &p.groups;
    let cl = &p.closures;
    let r = &p.response;
    d.set_item("regime", p.regime.as_str())?;
    d.set_item("t_br", finite_or_none(p.t_br))?;
    d.set_item("t_br_over_tau_f", finite_or_none(p.t_br_over_tau_f))?;
    d.set_item("breakup_rate", p.breakup_rate)?;
    d.set_item("breakup_rate_tau_p", p.breakup_rate * g.tau_p)?;
    d.set_item(
        "full_fragmentation_time",
        finite_or_none(p.full_fragmentation_time),
    )?;
    d.set_item("criterion_agrees", p.criterion_agrees)?;
    d.set_item("ad", g.ad)?;
    d.set_item("ad_eta", g.ad_eta)?;
    d.set_item("re_d", g.re_d)?;
    d.set_item("re_lambda", g.re_lambda)?;
    d.set_item("gamma", g.gamma)?;
    d.set_item("bond", cl.bond)?;
    d.set_item("tabor", finite_or_none(g.tabor))?;
    d.set_item("granular_temperature", cl.granular_temperature)?;
    d.set_item("solids_viscosity", cl.solids_viscosity)?;
    d.set_item("solids_pressure", cl.solids_pressure)?;
    d.set_item("tau_p", g.tau_p)?;
    d.set_item("tau_f", g.tau_f)?;
    d.set_item("u_rms", case.turbulence().u_rms)?;
    d.set_item("eta", case.turbulence().eta)?;
    d.set_item("epsilon", case.turbulence().epsilon)?;
    d.set_item("solid_fraction", case.solid_fraction())?;
    d.set_item("particles", case.particles())?;
    d.set_item("damping", format!("{:?}", r.damping).to_lowercase())?;
    d.set_item("damping_time", r.damping_time)?;
    d.set_item("omega_sq", r.omega_sq)?;
    d.set_item("ad_c", finite_or_none(Some(r.ad_c)))?;
    d.set_item("max_y", finite_or_none(Some(r.max_y)))?;
    d.set_item("model_t_br", finite_or_none(r.t_br))?;
    d.set_item("coefficients", coefficients_dict(py, c)?)?;
    Ok(d)
}

fn coefficients_dict<'py>(py: Python<'py>, c: &ModelCoefficients) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in coefficient_items(c) {
        d.set_item(k, v)?;
    }
    Ok(d)
}

fn coefficient_items(c: &ModelCoefficients) -> [(&'static str, f64); 8] {
    [
        ("c_f", c.c_f),
        ("c_k", c.c_k),
        ("c_d", c.c_d),
        ("c_b", c.c_b),
        ("c_theta", c.c_theta),
        ("rate_constant", c.rate_constant),
        ("ad_eta_crit", c.ad_eta_crit),
        ("ad_eta_instant", c.ad_eta_instant),
    ]
}

/// Predicts one case (paper section 4) and returns the dict of `gtab predict --json`.
#[pyfunction]
#[pyo3(signature = (*, case_file=None, coefficients=None, **fields))]
fn predict<'py>(
    py: Python<'py>,
    case_file: Option<PathBuf>,
    coefficients: Option<&Bound<'py, PyAny>>,
    fields: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut draft = Draft::from_file(case_file)?;
    for (name, v) in fields_of(fields)? {
        draft.set(name, scalar(name, &v)?);
    }
    let (case, c) = draft.resolve().map_err(value_error)?;
    let c = coefficients_arg(coefficients, c)?;
    let p = try_predict(&case, &c).map_err(value_error)?;
    prediction_dict(py, &case, &c, &p)
}

/// A batch column: a scalar for every row, or one value per row.
enum Column {
    Scalar(f64),
    Values(Vec<f64>),
}

fn column(py: Python<'_>, name: &str, v: &Bound<'_, PyAny>) -> PyResult<Column> {
    if let Ok(x) = v.extract::<f64>() {
        return Ok(Column::Scalar(x));
    }
    let np = py.import("numpy")?;
    let arr = np
        .call_method1("asarray", (v, "float64"))
        .map_err(|_| PyTypeError::new_err(format!("`{name}`: not a number or array of numbers")))?;
    let arr = np.call_method1("ravel", (arr,))?;
    let a: PyReadonlyArray1<'_, f64> = arr.extract()?;
    Ok(Column::Values(a.as_array().to_vec()))
}

/// One float output column of [`predict_batch`], from a row's case and prediction.
type OutputColumn = dyn Fn(&Case, &Prediction) -> f64;

/// The regime as the integer code of the C ABI (`GTAB_REGIME_*`).
fn regime_code(r: Regime) -> i8 {
    match r {
        Regime::Instantaneous => 0,
        Regime::Delayed => 1,
        Regime::None => 2,
    }
}

/// Predicts many cases at once (on all cores unless `threads` says otherwise; results do not
/// depend on it) and returns a dict of numpy arrays, one entry per row.
#[pyfunction]
#[pyo3(signature = (*, case_file=None, coefficients=None, threads=0, errors="raise", **fields))]
fn predict_batch<'py>(
    py: Python<'py>,
    case_file: Option<PathBuf>,
    coefficients: Option<&Bound<'py, PyAny>>,
    threads: usize,
    errors: &str,
    fields: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let raise = match errors {
        "raise" => true,
        "nan" => false,
        e => {
            return Err(PyValueError::new_err(format!(
                "errors = {e:?}: expected \"raise\" or \"nan\""
            )));
        }
    };
    let base = Draft::from_file(case_file)?;
    let mut cols = Vec::new();
    let mut n: Option<(usize, &str)> = None;
    for (name, v) in fields_of(fields)? {
        let col = column(py, name, &v)?;
        if let Column::Values(vals) = &col {
            match n {
                None => n = Some((vals.len(), name)),
                Some((m, first)) if m != vals.len() => {
                    return Err(PyValueError::new_err(format!(
                        "`{name}` has {} values but `{first}` has {m}: arrays must have one \
                         length (scalars apply to every row)",
                        vals.len()
                    )));
                }
                _ => {}
            }
        }
        cols.push((name, col));
    }
    let n = n.map(|(m, _)| m).unwrap_or(1);
    let file_coefficients = base.file.coefficients.unwrap_or_default();
    let c = coefficients_arg(coefficients, file_coefficients)?;
    let one = |i: usize| -> Result<(Case, Prediction), ModelError> {
        let mut d = base.clone();
        for (name, col) in &cols {
            let v = match col {
                Column::Scalar(x) => *x,
                Column::Values(v) => v[i],
            };
            d.set(name, v);
        }
        let (case, _) = d.resolve()?;
        let p = try_predict(&case, &c)?;
        Ok((case, p))
    };
    let results: Vec<Result<(Case, Prediction), ModelError>> = py
        .detach(|| {
            let par = || (0..n).into_par_iter().with_min_len(256).map(one).collect();
            match threads {
                0 => Ok(par()),
                1 => Ok((0..n).map(one).collect()),
                t => rayon::ThreadPoolBuilder::new()
                    .num_threads(t)
                    .build()
                    .map(|pool| pool.install(par))
                    .map_err(|e| format!("threads = {t}: {e}")),
            }
        })
        .map_err(PyValueError::new_err)?;
    if raise {
        if let Some((i, Err(e))) = results.iter().enumerate().find(|(_, r)| r.is_err()) {
            return Err(PyValueError::new_err(format!("row {i}: {e}")));
        }
    }
    let nan = f64::NAN;
    let get = |f: &OutputColumn| -> Vec<f64> {
        results
            .iter()
            .map(|r| r.as_ref().map(|(case, p)| f(case, p)).unwrap_or(nan))
            .collect()
    };
    let d = PyDict::new(py);
    let regime: Vec<i8> = results
        .iter()
        .map(|r| r.as_ref().map(|(_, p)| regime_code(p.regime)).unwrap_or(-1))
        .collect();
    d.set_item("regime", regime.into_pyarray(py))?;
    let valid: Vec<bool> = results.iter().map(|r| r.is_ok()).collect();
    d.set_item("valid", valid.into_pyarray(py))?;
    let float_columns: [(&str, &OutputColumn); 13] = [
        ("t_br", &|_, p| p.t_br.unwrap_or(f64::INFINITY)),
        ("t_br_over_tau_f", &|_, p| {
            p.t_br_over_tau_f.unwrap_or(f64::INFINITY)
        }),
        ("breakup_rate", &|_, p| p.breakup_rate),
        ("full_fragmentation_time", &|_, p| {
            p.full_fragmentation_time.unwrap_or(f64::INFINITY)
        }),
        ("ad", &|_, p| p.groups.ad),
        ("ad_eta", &|_, p| p.groups.ad_eta),
        ("re_d", &|_, p| p.groups.re_d),
        ("re_lambda", &|_, p| p.groups.re_lambda),
        ("tau_p", &|_, p| p.groups.tau_p),
        ("tau_f", &|_, p| p.groups.tau_f),
        ("u_rms", &|case, _| case.turbulence().u_rms),
        ("eta", &|case, _| case.turbulence().eta),
        ("epsilon", &|case, _| case.turbulence().epsilon),
    ];
    for (name, f) in float_columns {
        d.set_item(name, get(f).into_pyarray(py))?;
    }
    Ok(d)
}

/// The G-TAB coefficients (paper section 4): the paper's values unless overridden.
#[pyclass(module = "gtab._gtab", frozen)]
#[derive(Clone)]
struct Coefficients {
    inner: ModelCoefficients,
}

#[pymethods]
impl Coefficients {
    #[new]
    #[pyo3(signature = (**overrides))]
    fn new(overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut c = ModelCoefficients::default();
        if let Some(o) = overrides {
            for (k, v) in o.iter() {
                let k: String = k.extract()?;
                let v = scalar(&k, &v)?;
                match k.as_str() {
                    "c_f" => c.c_f = v,
                    "c_k" => c.c_k = v,
                    "c_d" => c.c_d = v,
                    "c_b" => c.c_b = v,
                    "c_theta" => c.c_theta = v,
                    "rate_constant" => c.rate_constant = v,
                    "ad_eta_crit" => c.ad_eta_crit = v,
                    "ad_eta_instant" => c.ad_eta_instant = v,
                    _ => {
                        return Err(PyTypeError::new_err(format!(
                            "unknown coefficient `{k}`; the coefficients are: c_f, c_k, c_d, \
                             c_b, c_theta, rate_constant, ad_eta_crit, ad_eta_instant"
                        )));
                    }
                }
            }
        }
        c.validate().map_err(value_error)?;
        Ok(Coefficients { inner: c })
    }

    /// Reads coefficients from a TOML file (as `gtab calibrate` writes them).
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        Ok(Coefficients {
            inner: ModelCoefficients::load(&path).map_err(value_error)?,
        })
    }

    /// The coefficients as a dict.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        coefficients_dict(py, &self.inner)
    }

    /// The coefficients as TOML text (what `load` reads).
    fn to_toml(&self) -> String {
        self.inner.to_toml_string()
    }

    #[getter]
    fn c_f(&self) -> f64 {
        self.inner.c_f
    }
    #[getter]
    fn c_k(&self) -> f64 {
        self.inner.c_k
    }
    #[getter]
    fn c_d(&self) -> f64 {
        self.inner.c_d
    }
    #[getter]
    fn c_b(&self) -> f64 {
        self.inner.c_b
    }
    #[getter]
    fn c_theta(&self) -> f64 {
        self.inner.c_theta
    }
    #[getter]
    fn rate_constant(&self) -> f64 {
        self.inner.rate_constant
    }
    #[getter]
    fn ad_eta_crit(&self) -> f64 {
        self.inner.ad_eta_crit
    }
    #[getter]
    fn ad_eta_instant(&self) -> f64 {
        self.inner.ad_eta_instant
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .extract::<PyRef<'_, Coefficients>>()
            .is_ok_and(|o| o.inner == self.inner)
    }

    fn __repr__(&self) -> String {
        let items: Vec<String> = coefficient_items(&self.inner)
            .iter()
            .map(|(k, v)| format!("{k}={v:?}"))
            .collect();
        format!("Coefficients({})", items.join(", "))
    }
}

/// One aggregate parcel's G-TAB state, advanced step by step in the turbulence it meets
/// (the exact marching of the parcel API; with constant turbulence it breaks at t_br).
#[pyclass(module = "gtab._gtab")]
struct Parcel {
    draft: Draft,
    coefficients: ModelCoefficients,
    state: ParcelState,
}

#[pymethods]
impl Parcel {
    /// A freshly released aggregate (at rest, N_c = N_p) of the case given as `predict`'s.
    #[new]
    #[pyo3(signature = (*, case_file=None, coefficients=None, **fields))]
    fn new(
        case_file: Option<PathBuf>,
        coefficients: Option<&Bound<'_, PyAny>>,
        fields: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let mut draft = Draft::from_file(case_file)?;
        for (name, v) in fields_of(fields)? {
            draft.set(name, scalar(name, &v)?);
        }
        let (case, c) = draft.resolve().map_err(value_error)?;
        let coefficients = coefficients_arg(coefficients, c)?;
        Ok(Parcel {
            state: ParcelState::new(&case),
            draft,
            coefficients,
        })
    }

    /// Advances the parcel by `dt` seconds; keywords (e.g. `k=..., epsilon=...`) give the local
    /// conditions over the step, over the case the parcel was made with. Returns the step:
    /// regime, broke_in_step, breakup_time_in_step (None if it did not break in the step),
    /// released and breakup_rate.
    #[pyo3(signature = (dt, **local))]
    fn advance<'py>(
        &mut self,
        py: Python<'py>,
        dt: f64,
        local: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        if !(dt.is_finite() && dt >= 0.0) {
            return Err(PyValueError::new_err(format!(
                "dt = {dt:e} is out of range: a finite number >= 0 s"
            )));
        }
        let mut d = self.draft.clone();
        for (name, v) in fields_of(local)? {
            d.set(name, scalar(name, &v)?);
        }
        let (case, _) = d.resolve().map_err(value_error)?;
        let step = self.state.advance(&case, &self.coefficients, dt);
        let out = PyDict::new(py);
        out.set_item("regime", step.regime.as_str())?;
        out.set_item("broke_in_step", step.breakup_in_step.is_some())?;
        out.set_item("breakup_time_in_step", step.breakup_in_step)?;
        out.set_item("released", step.released)?;
        out.set_item("breakup_rate", step.breakup_rate)?;
        Ok(out)
    }

    /// Distortion y (4.7).
    #[getter]
    fn y(&self) -> f64 {
        self.state.y
    }
    /// dy/dt (1/s).
    #[getter]
    fn dydt(&self) -> f64 {
        self.state.dydt
    }
    /// Time since release (s).
    #[getter]
    fn age(&self) -> f64 {
        self.state.age
    }
    /// Particles still in the aggregate, N_c.
    #[getter]
    fn n_c(&self) -> f64 {
        self.state.n_c
    }
    /// Whether breakup has started.
    #[getter]
    fn broken(&self) -> bool {
        self.state.broken
    }
    /// Age at which breakup started (s), None before.
    #[getter]
    fn breakup_age(&self) -> Option<f64> {
        self.state.broken.then_some(self.state.breakup_age)
    }

    fn __repr__(&self) -> String {
        format!(
            "Parcel(y={:?}, dydt={:?}, age={:?}, n_c={:?}, broken={})",
            self.state.y,
            self.state.dydt,
            self.state.age,
            self.state.n_c,
            if self.state.broken { "True" } else { "False" }
        )
    }
}

#[pymodule]
fn _gtab(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", gtab::VERSION)?;
    m.add("FIELDS", FIELDS.to_vec())?;
    m.add("REGIME_INSTANTANEOUS", 0)?;
    m.add("REGIME_DELAYED", 1)?;
    m.add("REGIME_NONE", 2)?;
    m.add_function(wrap_pyfunction!(predict, m)?)?;
    m.add_function(wrap_pyfunction!(predict_batch, m)?)?;
    m.add_class::<Coefficients>()?;
    m.add_class::<Parcel>()?;
    Ok(())
}
