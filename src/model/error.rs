//! Errors of the G-TAB model: every one names the field, its value and what is allowed.

/// An invalid input or coefficient.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    /// A value outside its allowed range (non-finite values included).
    #[error("{field} = {value:e} is out of range: {allowed}")]
    OutOfRange {
        /// The input's name, as in the case file (e.g. `particle.diameter`).
        field: &'static str,
        /// The rejected value.
        value: f64,
        /// The allowed range, in words.
        allowed: String,
    },
    /// Values that are each valid but not together (e.g. solid fraction at or above its maximum).
    #[error("{field} = {value:e} is inconsistent: {reason}")]
    Inconsistent {
        /// The input's name.
        field: &'static str,
        /// The rejected value.
        value: f64,
        /// Why it conflicts with the other inputs.
        reason: String,
    },
    /// A coefficient file that cannot be read.
    #[error("{0}")]
    Parse(String),
}

impl ModelError {
    /// The name of the offending field, if there is one.
    pub fn field(&self) -> Option<&'static str> {
        match self {
            ModelError::OutOfRange { field, .. } | ModelError::Inconsistent { field, .. } => {
                Some(field)
            }
            ModelError::Parse(_) => None,
        }
    }
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(field: &'static str, value: f64) -> Result<f64, ModelError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(ModelError::OutOfRange {
            field,
            value,
            allowed: "a finite number > 0".into(),
        })
    }
}

/// Checks that `value` is finite and `>= 0`.
pub(crate) fn non_negative(field: &'static str, value: f64) -> Result<f64, ModelError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(ModelError::OutOfRange {
            field,
            value,
            allowed: "a finite number >= 0".into(),
        })
    }
}

/// Checks that `lo < value <= hi` (`lo_open`) or `lo <= value <= hi`.
pub(crate) fn in_range(
    field: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    lo_open: bool,
) -> Result<f64, ModelError> {
    let ok = value.is_finite() && value <= hi && if lo_open { value > lo } else { value >= lo };
    if ok {
        Ok(value)
    } else {
        let l = if lo_open { "(" } else { "[" };
        Err(ModelError::OutOfRange {
            field,
            value,
            allowed: format!("a number in {l}{lo}, {hi}]"),
        })
    }
}
