"""Type hints of the extension module (re-exported by ``gtab``)."""

import os
from typing import Any, Final, Literal, Optional, TypedDict, Union

import numpy as np
import numpy.typing as npt

__version__: Final[str]
FIELDS: Final[list[str]]
REGIME_INSTANTANEOUS: Final[int]
REGIME_DELAYED: Final[int]
REGIME_NONE: Final[int]

PathLike = Union[str, "os.PathLike[str]"]
Number = Union[float, int]
ArrayLike = Union[Number, npt.ArrayLike]

class Coefficients:
    """The G-TAB coefficients (paper section 4): the paper's values unless overridden.

    ``Coefficients(c_k=3e-4)`` changes one; ``Coefficients.load(path)`` reads a TOML file as
    ``gtab calibrate`` writes it. Invalid values raise ValueError naming the coefficient.
    """

    def __init__(
        self,
        *,
        c_f: float = ...,
        c_k: float = ...,
        c_d: float = ...,
        c_b: float = ...,
        c_theta: float = ...,
        rate_constant: float = ...,
        ad_eta_crit: float = ...,
        ad_eta_instant: float = ...,
    ) -> None: ...
    @staticmethod
    def load(path: PathLike) -> "Coefficients":
        """Reads coefficients from a TOML file."""
    def to_dict(self) -> dict[str, float]:
        """The coefficients by name."""
    def to_toml(self) -> str:
        """The coefficients as TOML text (what ``load`` reads)."""
    @property
    def c_f(self) -> float:
        """C_F of (4.2): turbulent forcing."""
    @property
    def c_k(self) -> float:
        """C_k of (4.3): cohesive restoring force."""
    @property
    def c_d(self) -> float:
        """C_d of (4.4): frictional damping."""
    @property
    def c_b(self) -> float:
        """C_b of (4.7): critical distortion."""
    @property
    def c_theta(self) -> float:
        """C_Theta of (4.6): granular temperature."""
    @property
    def rate_constant(self) -> float:
        """The constant of the breakup rate (4.15)."""
    @property
    def ad_eta_crit(self) -> float:
        """Ad_eta above which there is no breakup."""
    @property
    def ad_eta_instant(self) -> float:
        """Ad_eta at or below which breakup is instantaneous."""

CoefficientsArg = Optional[Union[Coefficients, PathLike]]

class Prediction(TypedDict):
    """One prediction: the keys and values of ``gtab predict --json`` (None for JSON null)."""

    regime: Literal["instantaneous", "delayed", "none"]
    t_br: Optional[float]
    t_br_over_tau_f: Optional[float]
    breakup_rate: float
    breakup_rate_tau_p: float
    full_fragmentation_time: Optional[float]
    criterion_agrees: bool
    ad: float
    ad_eta: float
    re_d: float
    re_lambda: float
    gamma: float
    bond: float
    tabor: Optional[float]
    granular_temperature: float
    solids_viscosity: float
    solids_pressure: float
    tau_p: float
    tau_f: float
    u_rms: float
    eta: float
    epsilon: float
    solid_fraction: float
    particles: float
    damping: str
    damping_time: float
    omega_sq: float
    ad_c: Optional[float]
    max_y: Optional[float]
    model_t_br: Optional[float]
    coefficients: dict[str, float]

def predict(
    *,
    case_file: Optional[PathLike] = None,
    coefficients: CoefficientsArg = None,
    particle_diameter: Number = ...,
    particle_density: Number = ...,
    hamaker: Number = ...,
    restitution: Number = ...,
    youngs_modulus: Number = ...,
    aggregate_diameter: Number = ...,
    solid_fraction: Number = ...,
    max_solid_fraction: Number = ...,
    particles: Number = ...,
    fluid_density: Number = ...,
    kinematic_viscosity: Number = ...,
    u_rms: Number = ...,
    eta: Number = ...,
    k: Number = ...,
    epsilon: Number = ...,
    re_lambda: Number = ...,
) -> Prediction:
    """Predicts one case: the regime, the time to breakup t_br (s, None for no breakup), the
    breakup rate (4.15) and the groups, as ``gtab predict --json`` prints them.

    Raises ValueError for an invalid value (naming the field and its range) and TypeError for
    an unknown keyword.
    """

def predict_batch(
    *,
    case_file: Optional[PathLike] = None,
    coefficients: CoefficientsArg = None,
    threads: int = 0,
    errors: Literal["raise", "nan"] = "raise",
    particle_diameter: ArrayLike = ...,
    particle_density: ArrayLike = ...,
    hamaker: ArrayLike = ...,
    restitution: ArrayLike = ...,
    youngs_modulus: ArrayLike = ...,
    aggregate_diameter: ArrayLike = ...,
    solid_fraction: ArrayLike = ...,
    max_solid_fraction: ArrayLike = ...,
    particles: ArrayLike = ...,
    fluid_density: ArrayLike = ...,
    kinematic_viscosity: ArrayLike = ...,
    u_rms: ArrayLike = ...,
    eta: ArrayLike = ...,
    k: ArrayLike = ...,
    epsilon: ArrayLike = ...,
    re_lambda: ArrayLike = ...,
) -> dict[str, npt.NDArray[Any]]:
    """Predicts one case per row: each field a scalar (every row) or an array (flattened; all
    arrays of one length). Returns arrays: ``regime`` (int8, ``REGIME_*``; -1 for an invalid
    row), ``valid`` (bool), and float64 ``t_br`` (+inf for no breakup), ``t_br_over_tau_f``,
    ``breakup_rate``, ``full_fragmentation_time``, ``ad``, ``ad_eta``, ``re_d``, ``re_lambda``,
    ``tau_p``, ``tau_f``, ``u_rms``, ``eta``, ``epsilon``.

    ``threads``: 0 all cores, 1 serial (e.g. under MPI), n a pool of n; the results do not
    depend on it. ``errors="raise"`` raises ValueError for the first invalid row (naming it);
    ``"nan"`` gives that row NaN, regime -1 and ``valid`` False. The GIL is released.
    """

class StepResult(TypedDict):
    regime: Literal["instantaneous", "delayed", "none"]
    broke_in_step: bool
    breakup_time_in_step: Optional[float]
    released: float
    breakup_rate: float

class Parcel:
    """One aggregate parcel's G-TAB state, advanced step by step in the turbulence it meets.

    Over each step the oscillator's coefficients are frozen and the state is advanced exactly,
    so any step is stable; with constant turbulence the parcel breaks at ``predict``'s t_br.
    """

    def __init__(
        self,
        *,
        case_file: Optional[PathLike] = None,
        coefficients: CoefficientsArg = None,
        **fields: Number,
    ) -> None:
        """A freshly released aggregate (at rest, N_c = N_p) of the case given as ``predict``'s."""
    def advance(self, dt: float, **local: Number) -> StepResult:
        """Advances by ``dt`` seconds in the local conditions ``local`` (e.g. ``k=``,
        ``epsilon=``), over the case the parcel was made with."""
    @property
    def y(self) -> float:
        """Distortion y (4.7)."""
    @property
    def dydt(self) -> float:
        """dy/dt (1/s)."""
    @property
    def age(self) -> float:
        """Time since release (s)."""
    @property
    def n_c(self) -> float:
        """Particles still in the aggregate, N_c."""
    @property
    def broken(self) -> bool:
        """Whether breakup has started."""
    @property
    def breakup_age(self) -> Optional[float]:
        """Age at which breakup started (s), None before."""
