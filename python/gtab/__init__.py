"""G-TAB: breakup of cohesive particle aggregates in turbulence.

The reduced-order model of Yao & Capecelatro, "Deagglomeration of cohesive particles by
turbulence", J. Fluid Mech. 911 A10 (2021), section 4, from Python. SI units throughout.

Cases are given by keyword with the names of ``gtab predict``'s flags (see ``FIELDS``);
keywords not given keep the paper's Re_lambda = 64, D = 20 d_p, A = 8e-19 J case, or the
values of ``case_file``, as the flags do. Turbulence is one of: ``u_rms`` and ``eta``; ``k`` and
``epsilon`` (RANS); ``re_lambda`` and ``eta``.

>>> import gtab
>>> p = gtab.predict(k=8.6, epsilon=8640.0)
>>> p["regime"]
'delayed'
"""

from ._gtab import (
    FIELDS,
    REGIME_DELAYED,
    REGIME_INSTANTANEOUS,
    REGIME_NONE,
    Coefficients,
    Parcel,
    __version__,
    predict,
    predict_batch,
)

__all__ = [
    "FIELDS",
    "REGIME_DELAYED",
    "REGIME_INSTANTANEOUS",
    "REGIME_NONE",
    "Coefficients",
    "Parcel",
    "__version__",
    "predict",
    "predict_batch",
]
