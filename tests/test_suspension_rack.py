"""The curves against the rack travel (steer ratio, camber per rack): their tangent at the reference
against the simulator's own kinematics, and their 1-sigma, which counts the rack travel's error,
against the scatter of noisy identifications (docs/suspension.md, "Curves")."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
from run_open_kinematics import DOUBLE_WISHBONE_WHEEL  # validation/, on pytest's path

from hardpoints import sim
from hardpoints._stats import chdtri
from hardpoints.io.model import read_model
from hardpoints.suspension import _Steered, _steered, wheel_angles
from hardpoints.suspension_spec import SuspensionSpec

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def steer_ratio_check():
    """examples/steer_ratio_check.py, imported as a module, its ``figures(model, noise, seed)`` (one
    simulation and identification) computed once per model, noise and seed: the docs' test runs its
    ``main``, whose noise-free identification and first 30 draws are those the sigma test takes."""
    spec = importlib.util.spec_from_file_location(
        "steer_ratio_check", ROOT / "examples" / "steer_ratio_check.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    compute, done = module.figures, {}

    def figures(model, noise: float, seed: int):
        key = (model.name, noise, seed)
        if key not in done:
            done[key] = compute(model, noise, seed)
        return done[key]

    module.figures = figures
    return module


def _angles_and_height(
    model, body: str, spec: SuspensionSpec, fz: list[float], rack: list[float]
) -> np.ndarray:
    """(heading, camber, wheel-centre height) per simulated load case, the upright seen from the
    ground, relative to the first case (deg, deg, mm)."""
    simulation = sim.simulate(model, fz=fz, rack=rack)
    b = simulation.model.body_names.index(body)
    R, t = simulation.equilibrium.R_g_b[:, b], simulation.equilibrium.t_g_b[:, b]
    R_rel = R @ R[0].T
    t_rel = t - np.einsum("lij,j->li", R_rel, t[0])
    camber, _, heading = wheel_angles(R_rel, spec)
    height = (np.einsum("lij,j->li", R_rel, spec.wheel_centre) + t_rel)[:, 2]
    return np.stack([heading, camber, height], axis=1)


def test_rack_tangents_of_the_double_wishbone_are_its_simulated_kinematics_with_the_height_held() -> None:
    # The double wishbone's joints are ideal: its hardpoints' linkage is its kinematics. The simulator
    # steers it with the load held, so its wheel lifts as it steers; the tangents with the height held
    # are the rack's rates less the bump rates times that lift: d/ds|z = d/ds|F - d/dF (dz/ds|F)/(dz/dF),
    # each by central differences (rack +-0.01 mm, load +-10 N) about 4 kN, rack 0.
    model = read_model("double-wishbone")
    h, f = 0.01, 10.0
    by_rack = _angles_and_height(model, "upright", DOUBLE_WISHBONE_WHEEL, [4000.0], [0.0, -h, h])
    loads = [4000.0, 4000.0 - f, 4000.0 + f]
    by_load = _angles_and_height(model, "upright", DOUBLE_WISHBONE_WHEEL, loads, [0.0])
    d_rack = (by_rack[2] - by_rack[1]) / (2 * h)
    d_load = (by_load[2] - by_load[1]) / (2 * f)
    held = d_rack[:2] - d_load[:2] * d_rack[2] / d_load[2]
    truth = sim.simulate(model, fz=[4000.0], rack=[0.0]).truth
    steered = _steered(truth, "chassis", DOUBLE_WISHBONE_WHEEL, (np.eye(3), np.zeros(3)))
    assert isinstance(steered, _Steered)
    tangents = steered.tangents(DOUBLE_WISHBONE_WHEEL)
    # central differences of steps 0.01 mm and 10 N: exact to ~1e-6 relative; the lift matters: the
    # load-held rates differ by 4e-4 (steer) and 3.5% (camber) relative
    np.testing.assert_allclose(tangents[0], held, rtol=1e-5)
    assert np.all(np.abs(d_rack[:2] - held) > 1e-4 * np.abs(held))


def test_rack_curves_sigma_counts_the_rack_travel_error_over_noisy_identifications(steer_ratio_check) -> None:
    # The mcpherson's paper cases identified afresh in each of 30 draws of 0.02 mm noise: the rack
    # travel's error (the inner tie-rod joint's location, weakly determined along X, moves the travel
    # as the tie rod turns) is most of the steer ratio's. The errors against the noise-free value,
    # over the stated sigma, squared and summed over the draws that state one, are within the
    # two-sided 99.8% chi-square interval. Without the rack travel's part the sigma is 0.00065 for an
    # RMSE of 0.005: the sum would be ~60 times its degrees of freedom. The identifications are
    # examples/steer_ratio_check.py's (``figures``: the steer ratio's and the camber per rack's
    # secant, its sigma, tangent and its sigma, each from ``hp.identify`` of a fresh simulation), its
    # noise-free one and its first 30 draws (seeds 1000 to 1029), identified once for both tests.
    model = read_model("mcpherson")
    clean = steer_ratio_check.figures(model, 0.0, 0)[0]
    draws = np.array([steer_ratio_check.figures(model, 0.02, 1000 + k)[0] for k in range(30)])
    for i in range(2):
        for j in (0, 2):  # the secant, the tangent
            sigma = draws[:, i, j + 1]
            stated = np.isfinite(sigma)
            n = int(stated.sum())
            assert n >= 12  # the rack joint's covariance is computable in most draws (67 of 100)
            z2 = float(np.sum(((draws[stated, i, j] - clean[i, j]) / sigma[stated]) ** 2))
            lo, hi = float(chdtri(n, 0.999)), float(chdtri(n, 0.001))
            assert lo < z2 < hi, (i, j, n, z2, lo, hi)


def test_docs_quote_what_steer_ratio_check_prints(steer_ratio_check, monkeypatch, capsys) -> None:
    # docs/suspension.md's block is what examples/steer_ratio_check.py prints (fixed seeds, each draw
    # identified afresh): numbers within 1e-4 relative (another machine's BLAS rounds otherwise, and
    # the iterative fits stop a few ulps elsewhere), shares of the 100 draws within their count's
    # tolerance, words exactly. The script's main runs here, as ``python
    # examples/steer_ratio_check.py`` runs it (its default arguments), its identifications shared
    # with the sigma test above.
    from figures import assert_figures_agree, docs_block

    text = (ROOT / "docs" / "suspension.md").read_text(encoding="utf-8")
    shown = docs_block(text, "steer_ratio_check.py` prints")
    monkeypatch.setattr(sys, "argv", [str(ROOT / "examples" / "steer_ratio_check.py")])
    capsys.readouterr()
    steer_ratio_check.main()
    out = capsys.readouterr().out
    assert_figures_agree(shown, out.rstrip("\n").splitlines(), rtol=1e-4, atol=1e-5, percent_of=100)
