"""The Python package against the command line: `gtab predict --json` on the same cases."""

import json
import math
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import gtab

ROOT = Path(__file__).resolve().parents[2]


def find_cli():
    """The `gtab` program: $GTAB_CLI, a cargo build of this repository, or PATH."""
    if os.environ.get("GTAB_CLI"):
        return os.environ["GTAB_CLI"]
    targets = [Path(os.environ["CARGO_TARGET_DIR"])] if os.environ.get("CARGO_TARGET_DIR") else []
    targets.append(ROOT / "target")
    for t in targets:
        for profile in ("debug", "release"):
            exe = t / profile / "gtab"
            if exe.is_file():
                return str(exe)
    return shutil.which("gtab")


CLI = find_cli()
if CLI is None and os.environ.get("CI"):
    raise RuntimeError("the gtab program is required in CI (cargo build, or set GTAB_CLI)")
needs_cli = pytest.mark.skipif(CLI is None, reason="gtab program not built (cargo build)")


def cli_predict(*args):
    out = subprocess.run([CLI, "predict", "--json", *args], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def flags(case):
    return [a for k, v in case.items() for a in (f"--{k.replace('_', '-')}", repr(float(v)))]


def assert_same(py, cli):
    assert set(py) == set(cli)
    for key, want in cli.items():
        got = py[key]
        if isinstance(want, float) and isinstance(got, float):
            assert got == pytest.approx(want, rel=1e-12, abs=0.0), key
        else:
            assert got == want, key


CASES = [
    {},  # the paper's Re_lambda = 64 case
    {"k": 8.6, "epsilon": 8640.0},
    {"k": 8.6, "epsilon": 8640.0, "hamaker": 5e-18},  # no breakup
    {"k": 8.6, "epsilon": 8640.0, "hamaker": 1e-21},  # instantaneous
    {"u_rms": 2.4, "eta": 25e-6, "aggregate_diameter": 200e-6, "particles": 682},
    {"re_lambda": 43.0, "eta": 20e-6 / 0.42, "particle_density": 1000.0, "youngs_modulus": 7e10},
    {"k": 0.5, "epsilon": 2.0, "fluid_density": 1000.0, "kinematic_viscosity": 1e-6, "solid_fraction": 0.5},
]


@needs_cli
@pytest.mark.parametrize("case", CASES)
def test_predict_equals_cli_json(case):
    # With no flag at all the CLI prints its Ad sweep: give the paper's hamaker explicitly.
    case = case or {"hamaker": 8e-19}
    assert_same(gtab.predict(**case), cli_predict(*flags(case)))


@needs_cli
def test_predict_with_case_file_and_coefficients_file_equals_cli(tmp_path):
    case = tmp_path / "case.toml"
    case.write_text(
        "[particle]\ndiameter = 20e-6\ndensity = 2650.0\nhamaker = 8e-19\n"
        "[aggregate]\ndiameter = 400e-6\n[turbulence]\nk = 8.6\nepsilon = 8640.0\n"
    )
    coef = tmp_path / "coef.toml"
    coef.write_text(gtab.Coefficients(c_k=3e-4, c_d=0.4).to_toml())
    py = gtab.predict(case_file=case, coefficients=str(coef), hamaker=1e-18)
    assert py["coefficients"]["c_k"] == 3e-4
    assert_same(py, cli_predict("--input", str(case), "--coefficients", str(coef), "--hamaker", "1e-18"))
    assert gtab.predict(case_file=case, coefficients=gtab.Coefficients.load(coef)) == gtab.predict(
        case_file=case, coefficients=coef
    )


def test_regimes_and_no_breakup_is_none():
    assert gtab.predict(k=8.6, epsilon=8640.0, hamaker=5e-18)["regime"] == "none"
    assert gtab.predict(k=8.6, epsilon=8640.0, hamaker=5e-18)["t_br"] is None
    assert gtab.predict(k=8.6, epsilon=8640.0, hamaker=1e-21)["t_br"] == 0.0


def test_errors_name_the_field():
    with pytest.raises(ValueError, match="particle.diameter"):
        gtab.predict(particle_diameter=-1.0)
    with pytest.raises(TypeError, match="unknown case field `hamakr`"):
        gtab.predict(hamakr=1e-19)
    with pytest.raises(ValueError, match="exactly one"):
        gtab.predict(k=1.0)  # k without epsilon
    with pytest.raises(TypeError, match="unknown coefficient"):
        gtab.Coefficients(c_kk=1.0)
    with pytest.raises(ValueError, match="c_k"):
        gtab.Coefficients(c_k=-1.0)


def k_epsilon_field(n=3000):
    rng = np.random.default_rng(7)
    return 10 ** rng.uniform(-1, 1.5, n), 10 ** rng.uniform(1, 4.5, n)


def test_predict_batch_equals_predict_row_by_row_on_any_threads():
    k, eps = k_epsilon_field()
    b = gtab.predict_batch(k=k, epsilon=eps, hamaker=8e-19)
    serial = gtab.predict_batch(k=k, epsilon=eps, hamaker=8e-19, threads=1)
    three = gtab.predict_batch(k=k, epsilon=eps, hamaker=8e-19, threads=3)
    for key in b:
        np.testing.assert_array_equal(b[key], serial[key], err_msg=key)
        np.testing.assert_array_equal(b[key], three[key], err_msg=key)
    assert b["t_br"].shape == (k.size,) and b["regime"].dtype == np.int8
    assert set(np.unique(b["regime"])) == {0, 1, 2}, "the field spans all three regimes"
    names = {"instantaneous": 0, "delayed": 1, "none": 2}
    for i in range(0, k.size, 97):
        p = gtab.predict(k=float(k[i]), epsilon=float(eps[i]), hamaker=8e-19)
        assert b["regime"][i] == names[p["regime"]]
        t_br = math.inf if p["t_br"] is None else p["t_br"]
        assert b["t_br"][i] == t_br
        assert b["breakup_rate"][i] == p["breakup_rate"]
        assert b["ad_eta"][i] == p["ad_eta"]


def test_predict_batch_material_arrays_and_errors():
    hamaker = np.array([1e-21, 8e-19, 5e-18])
    b = gtab.predict_batch(k=8.6, epsilon=8640.0, hamaker=hamaker)
    assert list(b["regime"]) == [gtab.REGIME_INSTANTANEOUS, gtab.REGIME_DELAYED, gtab.REGIME_NONE]
    assert b["t_br"][0] == 0.0 and math.isinf(b["t_br"][2])
    with pytest.raises(ValueError, match="must have one length"):
        gtab.predict_batch(k=[1.0, 2.0], epsilon=[1.0, 2.0, 3.0])
    bad = [8.6, -1.0, 8.6]
    with pytest.raises(ValueError, match="row 1"):
        gtab.predict_batch(k=bad, epsilon=8640.0)
    b = gtab.predict_batch(k=bad, epsilon=8640.0, errors="nan")
    assert list(b["valid"]) == [True, False, True]
    assert b["regime"][1] == -1 and math.isnan(b["t_br"][1])
    assert b["t_br"][0] == b["t_br"][2] > 0


def test_parcel_breaks_at_t_br_for_any_step():
    case = {"k": 8.6, "epsilon": 8640.0}
    t_br = gtab.predict(**case)["t_br"]
    for n in (1, 7, 50):
        parcel = gtab.Parcel(**case)
        assert parcel.breakup_age is None and not parcel.broken
        broke = []
        while not parcel.broken:
            step = parcel.advance(t_br / n)
            broke.append(step["broke_in_step"])
        assert parcel.breakup_age == pytest.approx(t_br, rel=1e-9)
        assert broke.count(True) == 1 and broke[-1]
    # Local conditions per step: a parcel in calmer turbulence breaks later.
    slow = gtab.Parcel(**case)
    while not slow.broken:
        slow.advance(t_br / 7, k=6.0, epsilon=5000.0)
    assert slow.breakup_age > t_br
    with pytest.raises(ValueError, match="dt"):
        slow.advance(-1.0)


def test_coefficients_round_trip():
    c = gtab.Coefficients()
    assert c.c_k == 2e-4 and c.rate_constant == 28.0
    assert gtab.Coefficients.load
    assert c == gtab.Coefficients(**c.to_dict())
    assert "c_theta=0.2" in repr(c)
    with pytest.raises(ValueError, match="no_such.toml"):
        gtab.Coefficients.load("no_such.toml")


def test_version_matches_the_crate():
    cargo = (ROOT / "Cargo.toml").read_text()
    assert f'version = "{gtab.__version__}"' in cargo
