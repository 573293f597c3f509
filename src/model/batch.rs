//! Batch evaluation over slices of cells, parallel with rayon (feature `parallel`) and
//! identical to the serial call: every cell is independent, so no result depends on the
//! schedule.

use super::coefficients::Coefficients;
use super::error::ModelError;
use super::inputs::{Case, Turbulence};
use super::predict::{Prediction, predict, try_predict};

/// Predicts every case into `out` (same length; panics otherwise, as slices of different
/// lengths are a programming error). Unchecked like [`predict`]: finite for validated cases
/// and coefficients; [`try_predict_batch`] checks every cell.
pub fn predict_batch(cases: &[Case], c: &Coefficients, out: &mut [Prediction]) {
    assert_eq!(
        cases.len(),
        out.len(),
        "predict_batch: cases and out differ in length"
    );
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        out.par_iter_mut()
            .zip(cases.par_iter())
            .with_min_len(1024)
            .for_each(|(o, case)| *o = predict(case, c));
    }
    #[cfg(not(feature = "parallel"))]
    predict_batch_serial(cases, c, out);
}

/// Predicts one material in many cells, as a RANS code has it: `base` gives the material,
/// aggregate and fluid, `turbulence[i]` the local turbulence of cell i. A cell with invalid
/// turbulence, or whose outputs overflow ([`Prediction::check`]), gets its error.
pub fn predict_cells(
    base: &Case,
    turbulence: &[Turbulence],
    c: &Coefficients,
) -> Vec<Result<Prediction, ModelError>> {
    let one = |t: &Turbulence| {
        base.with_turbulence(*t)
            .and_then(|case| try_predict(&case, c))
    };
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        turbulence.par_iter().with_min_len(1024).map(one).collect()
    }
    #[cfg(not(feature = "parallel"))]
    turbulence.iter().map(one).collect()
}

/// [`predict_batch`], then [`Prediction::check`] on every cell: the first cell whose outputs
/// are not finite, with its error.
pub fn try_predict_batch(
    cases: &[Case],
    c: &Coefficients,
    out: &mut [Prediction],
) -> Result<(), (usize, ModelError)> {
    predict_batch(cases, c, out);
    for (i, (p, case)) in out.iter().zip(cases).enumerate() {
        p.check(case, c).map_err(|e| (i, e))?;
    }
    Ok(())
}

/// The serial reference of [`predict_batch`].
pub fn predict_batch_serial(cases: &[Case], c: &Coefficients, out: &mut [Prediction]) {
    for (o, case) in out.iter_mut().zip(cases) {
        *o = predict(case, c);
    }
}
