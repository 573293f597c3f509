//! The physical range of every input of the model, in one table.
//!
//! Every check of an input (Rust [`super::Case`], the case file, the CLI flags and CSV columns,
//! the C ABI) goes through [`check`] against [`INPUTS`], so a value is accepted or refused the
//! same way wherever it comes from, and the README's table of inputs is this table. The bounds
//! are wide (nanoparticles to centimetre grains, gases to liquids) but finite: inside them every
//! group and closure of a prediction stays far from overflow, and a prediction whose outputs are
//! not finite anyway is refused by [`super::Prediction::check`] naming the most extreme input.

use super::error::ModelError;

/// The allowed interval of one input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// The input's name, as in the case file (`particle.diameter`).
    pub key: &'static str,
    /// Lower bound.
    pub lo: f64,
    /// Whether the lower bound itself is excluded.
    pub lo_open: bool,
    /// Upper bound (included).
    pub hi: f64,
    /// SI unit ("" for a dimensionless input).
    pub unit: &'static str,
    /// A typical value (the paper's): the yardstick of "most extreme input" in overflow errors.
    pub typical: f64,
}

const fn r(
    key: &'static str,
    lo: f64,
    lo_open: bool,
    hi: f64,
    unit: &'static str,
    typical: f64,
) -> Range {
    Range {
        key,
        lo,
        lo_open,
        hi,
        unit,
        typical,
    }
}

/// Every input of the model with its allowed interval.
pub const INPUTS: &[Range] = &[
    r("particle.diameter", 1e-9, false, 1e-2, "m", 20e-6),
    r("particle.density", 1.0, false, 1e5, "kg/m^3", 2650.0),
    r("particle.hamaker", 0.0, false, 1e-15, "J", 8e-19),
    r("particle.restitution", 0.0, true, 1.0, "", 0.9),
    r("particle.youngs_modulus", 1e3, false, 1e13, "Pa", 7e10),
    r("aggregate.diameter", 1e-9, false, 1.0, "m", 400e-6),
    r("aggregate.solid_fraction", 0.0, true, 1.0, "", 0.6),
    r("aggregate.max_solid_fraction", 0.0, true, 1.0, "", 0.64),
    r("aggregate.particles", 1.0, false, 1e12, "", 5484.0),
    r("fluid.density", 1e-3, false, 1e5, "kg/m^3", 1.2),
    r(
        "fluid.kinematic_viscosity",
        1e-9,
        false,
        1.0,
        "m^2/s",
        1.5e-5,
    ),
    r("turbulence.u_rms", 0.0, true, 1e4, "m/s", 2.4),
    r("turbulence.eta", 1e-9, false, 1.0, "m", 25e-6),
    r("turbulence.k", 0.0, true, 1e8, "m^2/s^2", 8.6),
    r("turbulence.epsilon", 0.0, true, 1e20, "m^2/s^3", 8640.0),
    r("turbulence.re_lambda", 0.0, true, 1e5, "", 64.0),
    r(
        "options.surface_energy_distance",
        1e-12,
        false,
        1e-6,
        "m",
        super::groups::SURFACE_ENERGY_DISTANCE,
    ),
    r("options.saturation_distance", 1e-12, false, 1e-6, "m", 1e-9),
    r("options.viscosity_exponent", 0.0, false, 10.0, "", 1.75),
    r("options.bond_factor", 0.0, false, 1e3, "", 1.47),
    r("options.default_solid_fraction", 0.0, true, 1.0, "", 0.6),
    r("options.max_solid_fraction", 0.0, true, 1.0, "", 0.64),
    r("coefficients.c_f", 0.0, true, 1e6, "", 0.8),
    r("coefficients.c_k", 0.0, true, 1e6, "", 2e-4),
    r("coefficients.c_d", 0.0, false, 1e6, "", 0.3),
    r("coefficients.c_b", 0.0, true, 1e6, "", 1.0),
    r("coefficients.c_theta", 0.0, true, 1e6, "", 0.2),
    r("coefficients.rate_constant", 0.0, false, 1e6, "", 28.0),
    r("coefficients.ad_eta_crit", 0.0, true, 1e6, "", 1.8),
    r("coefficients.ad_eta_instant", 0.0, false, 1e6, "", 0.5),
];

/// The range of `key` (a name of [`INPUTS`]; anything else is a programming error).
pub fn range(key: &str) -> &'static Range {
    INPUTS
        .iter()
        .find(|r| r.key == key)
        .unwrap_or_else(|| panic!("no range for {key}"))
}

/// A bound or a value as people write it: `0`, `-1`, `0.64`, `1e-9`, `1e6` (never 309 digits).
pub fn fmt_bound(x: f64) -> String {
    if x == 0.0 || (1e-3..1e4).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

impl Range {
    /// Whether `v` is inside (NaN and infinities never are).
    pub fn contains(&self, v: f64) -> bool {
        v.is_finite()
            && v <= self.hi
            && if self.lo_open {
                v > self.lo
            } else {
                v >= self.lo
            }
    }

    /// The interval in words, e.g. `a number in [1e-09, 0.01] m`.
    pub fn describe(&self) -> String {
        let l = if self.lo_open { "(" } else { "[" };
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        format!(
            "a number in {l}{}, {}]{unit}",
            fmt_bound(self.lo),
            fmt_bound(self.hi)
        )
    }
}

/// Checks `v` against the range of `key`; the error names the key, the value and the range.
pub fn check(key: &'static str, v: f64) -> Result<f64, ModelError> {
    let r = range(key);
    if r.contains(v) {
        Ok(v)
    } else {
        Err(ModelError::OutOfRange {
            field: r.key,
            value: v,
            allowed: r.describe(),
        })
    }
}

/// Of `(key, value)` pairs, the one farthest from its typical value in orders of magnitude
/// (zeros skipped): the input an overflow is blamed on.
pub fn most_extreme(values: &[(&'static str, f64)]) -> Option<(&'static str, f64)> {
    values
        .iter()
        .filter(|(_, v)| *v != 0.0 && v.is_finite())
        .map(|&(k, v)| {
            let t = range(k).typical;
            (k, v, (v.abs() / t).log10().abs())
        })
        .max_by(|a, b| a.2.total_cmp(&b.2))
        .map(|(k, v, _)| (k, v))
}

/// The line and column (1-based) of the value of dotted `key` (`particle.density`) in TOML
/// `text`, from toml's spans; None where the key is not written in the file.
pub fn locate(text: &str, key: &str) -> Option<(usize, usize)> {
    let doc = toml::de::DeTable::parse(text).ok()?;
    let mut table = doc.get_ref();
    let parts: Vec<&str> = key.split('.').collect();
    let mut span = None;
    for (i, part) in parts.iter().enumerate() {
        let (_, v) = table.iter().find(|(k, _)| k.get_ref().as_ref() == *part)?;
        span = Some(v.span());
        if i + 1 < parts.len() {
            table = v.get_ref().as_table()?;
        }
    }
    let start = span?.start.min(text.len());
    let before = &text[..start];
    let line = before.matches('\n').count() + 1;
    let col = before.rfind('\n').map_or(start, |p| start - p - 1) + 1;
    Some((line, col))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_typical_value_is_in_its_range_and_bounds_print_short() {
        for r in INPUTS {
            assert!(r.contains(r.typical), "{}", r.key);
            assert!(r.describe().len() < 60, "{}", r.describe());
        }
        assert_eq!(fmt_bound(1e12), "1e12");
        assert_eq!(fmt_bound(0.64), "0.64");
    }

    #[test]
    fn locate_finds_the_value_of_a_dotted_key() {
        let text = "[particle]\ndiameter = 20e-6\n  density = -3.0\n";
        assert_eq!(locate(text, "particle.density"), Some((3, 13)));
        assert_eq!(locate(text, "particle.hamaker"), None);
    }
}
