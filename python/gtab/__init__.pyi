from ._gtab import (
    FIELDS as FIELDS,
    REGIME_DELAYED as REGIME_DELAYED,
    REGIME_INSTANTANEOUS as REGIME_INSTANTANEOUS,
    REGIME_NONE as REGIME_NONE,
    Coefficients as Coefficients,
    Parcel as Parcel,
    Prediction as Prediction,
    StepResult as StepResult,
    __version__ as __version__,
    predict as predict,
    predict_batch as predict_batch,
)
