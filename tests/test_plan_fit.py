"""hardpoints.plan for the fit's stiffnesses (plan_for="fit", --for fit): the prediction is the fit's
own covariance, the exchange finds the best set, a stiffness the inputs cannot pin is named with the
load case that would, and docs/plan.md quotes what examples/plan_stiffness_check.py prints."""

from __future__ import annotations

import copy
import itertools
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hardpoints import io, sim
from hardpoints.errors import InputError, OptionError
from hardpoints.fit import Loads, fit, load_case_information
from hardpoints.io.model import model_from_document
from hardpoints.plan import _rows, candidate_grid, plan_load_cases

NOISE_MM = 0.025
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def model():
    return io.read_model("mcpherson")


@pytest.fixture(scope="module")
def pool(model):
    return candidate_grid(model, {"fz": [1000.0, 4000.0, 7000.0], "rack": [-40.0, 0.0, 40.0]})


def _measured(model, loads: Loads):
    """The noise-free measurement of ``model`` in the load cases ``loads`` (the first the reference),
    and its loads: each load case simulated alone, in the order of ``loads``."""
    cases = [
        sim.simulate(model, inputs={name: [float(v[k])] for name, v in loads.inputs.items()})
        for k in range(len(loads.load_cases))
    ]
    points = np.concatenate([c.measurement.points for c in cases])
    m = cases[0].measurement
    measurement = type(m)(points, loads.load_cases, m.parts, m.marks, reference=loads.load_cases[0])
    inputs = {name: np.concatenate([c.inputs[name] for c in cases]) for name in model.inputs}
    return measurement, Loads(loads.load_cases, inputs)


def test_the_plans_prediction_is_what_the_fit_reports_for_the_plan(model, pool):
    """Each free stiffness's relative 1-sigma and each hardpoint's root-sum-square 1-sigma, as the
    plan predicts them, against fit() of the plan's load cases simulated noise-free (the truth as the
    start: the fit's covariance is at the model's values)."""
    plan = plan_load_cases(model, candidates=pool, cases=5, noise_mm=NOISE_MM, plan_for="fit", probe=False)
    measurement, loads = _measured(model, plan.loads)
    result = fit(measurement, model, loads, noise_mm=NOISE_MM)
    assert result.rms_mm < 1e-8
    # the plan predicts the information's share of the fit's covariance (its first order; the fit
    # adds the second-order share of its curvature)
    names = [p.name for p in result.parameters]
    first = dict(zip(names, np.sqrt(np.diag(result.first_order_covariance))))
    values = {p.name: p.value for p in result.parameters}
    for p in plan.parameters:
        if p.kind == "stiffness":
            assert p.relative_sigma == pytest.approx(first[p.name] / values[p.name], rel=1e-6)
        else:
            sigmas = [first[f"{p.name}.{axis}"] for axis in "xyz"]
            assert p.sigma == pytest.approx(np.sqrt(np.sum(np.square(sigmas))), rel=1e-6)
    assert plan.value == pytest.approx(max(p.relative_sigma for p in plan.parameters if p.in_criterion))


@pytest.mark.parametrize("criterion", ["worst", "d-optimal"])
def test_the_exchange_finds_the_set_an_exhaustive_search_finds(model, pool, criterion):
    """On 9 candidates, 4 load cases (the reference and 3 of 8: 56 sets), the plan's criterion is the
    smallest over every set, each set's marginal covariance from its summed information."""
    plan = plan_load_cases(
        model, candidates=pool, cases=4, noise_mm=NOISE_MM, plan_for="fit", criterion=criterion, probe=False
    )
    information = load_case_information(model, _rows(model, pool))
    stiffness = information.parameters.log
    reference = pool.load_cases.index("fz4000_rack0")
    best = np.inf
    for chosen in itertools.combinations([k for k in range(9) if k != reference], 3):
        marginal = information.marginal(information.information([reference, *chosen]), NOISE_MM)
        if criterion == "worst":
            value = marginal.sigma[stiffness].max()
        else:
            value = np.linalg.slogdet(marginal.covariance[np.ix_(stiffness, stiffness)])[1]
        best = min(best, value)
    assert plan.value == pytest.approx(best, rel=1e-9)
    assert plan.loads.load_cases[0] == "fz4000_rack0"


def test_a_stiffness_the_inputs_cannot_pin_is_named_with_the_load_case_that_would(model, pool):
    """At 0.05 mm the stiff bushing A's radial stiffness is above 50% in any 5 of the 3 x 3 grid: the
    plan says so and that a longitudinal force at the contact patch would pin it. The figure it gives
    is what fit() reports for the plan plus that load case, on the model loaded that way."""
    plan = plan_load_cases(model, candidates=pool, cases=5, noise_mm=0.05, plan_for="fit")
    assert not plan.parameter("bushing_A.radial").determined
    note = next(n for n in plan.notes if n.startswith("'bushing_A.radial' is not determined by the plan"))
    best = next(a for a in plan.remedies if a.parameter == "bushing_A.radial")
    assert best.load_case == "a longitudinal (X) force of 3500 N at contact_patch on spindle"
    assert f"{best.load_case}: {100 * best.relative_sigma:.3g}%" in note
    document = copy.deepcopy(model.document)
    document["inputs"]["fx"] = 0.0
    document["loads"].append(
        {
            "name": "tyre_fx",
            "body": "spindle",
            "at": "contact_patch",
            "direction": [1.0, 0.0, 0.0],
            "input": "fx",
        }
    )
    loaded = model_from_document(document, "mcpherson with a longitudinal force")
    cases = Loads(
        (*plan.loads.load_cases, "fx3500"),
        {
            "fz": [*plan.loads.inputs["fz"], 4000.0],
            "rack": [*plan.loads.inputs["rack"], 0.0],
            "fx": [0.0] * 5 + [3500.0],
        },
    )
    measurement, loads = _measured(loaded, cases)
    result = fit(measurement, loaded, loads, noise_mm=0.05)
    k = next(i for i, p in enumerate(result.parameters) if p.name == "bushing_A.radial")
    radial = result.parameters[k]
    # the plan predicts the first-order share (the information's) of what the fit reports
    first = np.sqrt(result.first_order_covariance[k, k])
    assert best.relative_sigma == pytest.approx(first / radial.value, rel=1e-6)
    assert radial.sigma >= first
    assert best.relative_sigma < 0.5 < plan.parameter("bushing_A.radial").relative_sigma


def _cli(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "hardpoints", *args], cwd=cwd, capture_output=True, text=True
    )


def test_plan_for_fit_writes_a_loads_file_and_prints_every_stiffness(tmp_path):
    run = _cli("plan", "mcpherson", "--inputs", "fz=1000:7000:3, rack=-40:40:3", "--cases", "5",
               "--for", "fit", "--noise-mm", "0.025", "--output", "loads.csv", cwd=tmp_path)  # fmt: skip
    assert run.returncode == 0, run.stderr
    loads = io.read_loads(tmp_path / "loads.csv")
    assert len(loads.load_cases) == 5 and (loads.inputs["fz"][0], loads.inputs["rack"][0]) == (4000.0, 0.0)
    for name in ("bushing_B.radial", "bushing_A.radial", "top_mount.axial", "coil_spring.rate", "front_ball"):
        assert re.search(rf"^{re.escape(name)} ", run.stdout, re.MULTILINE), run.stdout
    assert "paper's 9 1-sigma" in run.stdout
    assert "'bushing_A.radial' is the stiffness the plan determines least well" in run.stderr


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["mcpherson", "--for", "fot"], "plan_for (--for) must be one of joints, fit"),
        (["mcpherson", "--for", "fit", "--target", "front_ball=1"], "leave out the targets"),
        (["double-wishbone", "--for", "fit"], "the model has no [fit] table"),
    ],
)
def test_plan_for_fit_refuses_bad_input_in_one_line(tmp_path, args, message):
    run = _cli("plan", *args[:1], "--inputs", "fz=1000:7000:3", *args[1:], cwd=tmp_path)
    assert run.returncode == 1
    assert run.stderr.count("\n") == 1 and message in run.stderr


def test_a_model_that_frees_no_stiffness_is_refused(model, pool):
    document = copy.deepcopy(model.document)
    document["fit"] = {"free": ["front_ball"]}
    geometry = model_from_document(document, "mcpherson, geometry only")
    with pytest.raises(InputError, match="frees no stiffness or rate in its \\[fit\\] table"):
        plan_load_cases(geometry, candidates=pool, cases=3, plan_for="fit")
    with pytest.raises(OptionError, match="leave out the targets"):
        plan_load_cases(model, candidates=pool, cases=3, plan_for="fit", targets_mm={"front_ball": 1.0})


def test_docs_quote_what_plan_stiffness_check_predicts():
    """docs/plan.md's block is printed by examples/plan_stiffness_check.py. The predictions (the plan,
    its criterion, the stiffnesses' and hardpoints' predicted 1-sigma on the nominal model and on the
    perturbed corner, the note) are printed again here (--draws 0, a few seconds) and compared within
    1e-6 relative (an eigen-decomposition's rounding, and the printed digits); the draws' lines (400
    fits, minutes) are the script's to reprint, not this test's. Timing lines are left out."""
    from figures import docs_block, figures_agree

    text = (ROOT / "docs" / "plan.md").read_text(encoding="utf-8")
    shown = [line for line in docs_block(text, "plan_stiffness_check.py` prints") if line.strip()]
    out = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "plan_stiffness_check.py"), "--draws", "0"],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    timing = re.compile(r"\(\d+(\.\d+)? s[,)]")
    printed = [line for line in out.splitlines() if line.strip() and not timing.search(line)]
    assert len(printed) >= 16
    for line in printed:
        assert any(figures_agree(s, line, rtol=1e-6) for s in shown), f"not in docs/plan.md: {line!r}"
