//! Errors of the G-TAB model: every one names the field, its value and what is allowed.

/// An invalid input or coefficient.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    /// A value outside its allowed range (non-finite values included).
    #[error("{field} = {} is out of range: {allowed}", super::ranges::fmt_bound(*value))]
    OutOfRange {
        /// The input's name, as in the case file (e.g. `particle.diameter`).
        field: &'static str,
        /// The rejected value.
        value: f64,
        /// The allowed range, in words.
        allowed: String,
    },
    /// Values that are each valid but not together (e.g. solid fraction at or above its maximum).
    #[error("{field} = {} is inconsistent: {reason}", super::ranges::fmt_bound(*value))]
    Inconsistent {
        /// The input's name.
        field: &'static str,
        /// The rejected value.
        value: f64,
        /// Why it conflicts with the other inputs.
        reason: String,
    },
    /// A prediction whose outputs overflow although every input is in range: blamed on the
    /// input farthest from its typical value.
    #[error(
        "{output} = {value} is not finite: the inputs overflow the model; the most extreme \
         input is {field} = {input:e}"
    )]
    NonFinite {
        /// The output that is not finite (e.g. `closures.bond`).
        output: &'static str,
        /// Its value.
        value: f64,
        /// The input blamed.
        field: &'static str,
        /// The blamed input's value.
        input: f64,
    },
    /// An error of a value written in a file, at the value's line and column.
    #[error("{file}:{line}:{column}: {inner}")]
    At {
        /// The file.
        file: String,
        /// 1-based line of the value.
        line: usize,
        /// 1-based column of the value.
        column: usize,
        /// The error of the value (not a `source`: the message holds it, once).
        inner: Box<ModelError>,
    },
    /// A coefficient file that cannot be read.
    #[error("{0}")]
    Parse(String),
}

impl ModelError {
    /// The name of the offending field, if there is one.
    pub fn field(&self) -> Option<&'static str> {
        match self {
            ModelError::OutOfRange { field, .. }
            | ModelError::Inconsistent { field, .. }
            | ModelError::NonFinite { field, .. } => Some(field),
            ModelError::At { inner, .. } => inner.field(),
            ModelError::Parse(_) => None,
        }
    }
}

/// `s` cut to at most `max` bytes (at a character boundary), saying how much was cut: a value
/// echoed into a message (a 100 MB line) must not make the message as long.
pub fn clip(s: &str, max: usize) -> std::borrow::Cow<'_, str> {
    if s.len() <= max {
        return s.into();
    }
    let mut end = max;
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    format!("{}... ({} more bytes)", &s[..end], s.len() - end).into()
}
