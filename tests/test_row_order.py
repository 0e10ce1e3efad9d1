"""The order of a file's rows changes no bit of the result (issue 23): the rows of a CSV shuffled so
that its load cases first appear in another order, the reference the same, give the same result
file but for the order of the load cases, and every per-load-case array in that order; other
labels of the same load cases give the same file but for the labels."""

from __future__ import annotations

import json
import random
from pathlib import Path

import numpy as np
import pytest

import hardpoints as hp
from hardpoints.io.csv import measurement_csv_text, read_measurement_csv
from hardpoints.io.result import result_to_dict, sidecar_arrays
from hardpoints.noise import NoiseModel
from hardpoints.testing import pseudo_mcpherson

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "pseudo_mcpherson"


def _shuffled(text: str, seed: int, first: str | None) -> str:
    """The rows of CSV ``text`` in a random order; with ``first``, a row of that load case first (it
    stays the file's first load case: its default reference)."""
    header, *rows = text.splitlines()
    random.Random(seed).shuffle(rows)
    if first is not None:
        k = next(k for k, row in enumerate(rows) if row.split(",", 1)[0] == first)
        rows.insert(0, rows.pop(k))
    return "\n".join([header, *rows]) + "\n"


def _first_appearance(text: str) -> list[str]:
    return list(dict.fromkeys(row.split(",", 1)[0] for row in text.splitlines()[1:]))


def _document(result: hp.Result) -> tuple[str, list[str], dict[str, np.ndarray]]:
    """The result file's JSON with its per-load-case arrays in a sidecar (what the order of the load
    cases may change), without ``load_cases`` and ``source``; the load cases; the sidecar's arrays."""
    document = result_to_dict(result, sidecar_name="result.cases.npz")
    load_cases = document.pop("load_cases")
    document.pop("source")
    return json.dumps(document), load_cases, sidecar_arrays(result)


def _assert_the_same_but_for_the_order(a: hp.Result, b: hp.Result) -> None:
    """``a`` and ``b`` hold the same file, to the byte, but for the order of their load cases; each
    sidecar array of ``b`` is ``a``'s in ``b``'s order (the load cases are the last axis of a part's
    ``mark_residuals_mm``, (M, L), the first of the others)."""
    text_a, cases_a, arrays_a = _document(a)
    text_b, cases_b, arrays_b = _document(b)
    assert cases_a != cases_b and sorted(cases_a) == sorted(cases_b)  # else the test proves nothing
    assert text_a == text_b
    assert arrays_a.keys() == arrays_b.keys()
    where = [cases_a.index(case) for case in cases_b]
    for key, array in arrays_a.items():
        reordered = array[:, where] if key.endswith("mark_residuals_mm") else array[where]
        assert np.array_equal(reordered, arrays_b[key], equal_nan=True), key


def _identify(path: Path, mechanism: hp.Mechanism, **options) -> hp.Result:
    return hp.identify(read_measurement_csv(path), mechanism, **options)


def _two_files(tmp_path: Path, text: str, seed: int, first: str | None) -> tuple[Path, Path]:
    (tmp_path / "a.csv").write_text(text)
    shuffled = _shuffled(text, seed, first)
    assert _first_appearance(shuffled) != _first_appearance(text)
    (tmp_path / "b.csv").write_text(shuffled)
    return tmp_path / "a.csv", tmp_path / "b.csv"


OPTIONS = {
    "closed form": {"estimator": "closed_form"},
    "closed form, Monte Carlo": {"estimator": "closed_form", "monte_carlo": 40, "seed": 7},
    "maximum likelihood": {"estimator": "maximum_likelihood"},
}


@pytest.mark.parametrize("options", OPTIONS.values(), ids=OPTIONS.keys())
def test_the_example_shuffled_gives_the_same_result_to_the_bit(tmp_path, options):
    # Before the load cases were put in one order for the computation, this moved the strut and the
    # inner tie-rod joint in their last bits, and the Monte Carlo drew other noise for each load case.
    mechanism = hp.read_mechanism(EXAMPLE / "mechanism.toml")
    a, b = _two_files(tmp_path, (EXAMPLE / "marks.csv").read_text(), seed=1, first="0")
    one, other = _identify(a, mechanism, **options), _identify(b, mechanism, **options)
    assert other.reference_load_case == one.reference_load_case == "0"
    assert other.load_cases == tuple(_first_appearance(b.read_text()))  # the result keeps the file's order
    _assert_the_same_but_for_the_order(one, other)


def _faulty_corner() -> tuple[hp.Measurement, hp.Mechanism]:
    """The noisy corner with two marks of the spindle swapped in load case '5', a mark of the front
    arm missing in '3', one of the steering rod 1 mm off in '6' and one of the rear arm in the
    reference, '0'."""
    scene = pseudo_mcpherson(np.random.default_rng(3), noise_mm=0.02, body_motion=True)
    m = scene.measurement
    points = m.points.copy()
    spindle, arm, rod, rear = (m.part_index(p) for p in ("spindle", "front_arm", "steering_rod", "rear_arm"))
    points[5, spindle, [0, 2]] = points[5, spindle, [2, 0]]
    points[3, arm, 1] = np.nan
    points[6, rod, 2] += [0.9, -0.5, 0.4]
    points[0, rear, 1] += [0.0, 1.2, 0.0]
    return hp.Measurement(points, m.load_cases, m.parts, m.marks), scene.mechanism


@pytest.mark.parametrize("estimator", ["closed_form", "maximum_likelihood"])
def test_a_screened_measurement_shuffled_gives_the_same_result_to_the_bit(tmp_path, estimator):
    measurement, mechanism = _faulty_corner()
    a, b = _two_files(tmp_path, measurement_csv_text(measurement), seed=2, first="0")
    one, other = _identify(a, mechanism, estimator=estimator), _identify(b, mechanism, estimator=estimator)
    said = " | ".join(one.warnings)
    assert "mark '1' of part 'spindle' and mark '3' of part 'spindle' are swapped" in said
    assert "exchanged back" in said
    assert "mark '3' of part 'steering_rod' in load case '6' is" in said
    assert "mark '2' of part 'rear_arm' in the reference load case" in said
    front_arm = next(part for part in one.parts if part.name == "front_arm")
    assert np.isnan(front_arm.mark_residuals_mm[one.load_cases.index("3"), 1])  # not measured
    _assert_the_same_but_for_the_order(one, other)


#: The example's load cases renamed.
WORDS = (
    "static",
    "bump_40",
    "bump_10",
    "Rebound_20",
    "rebound_5",
    "steer_left",
    "steer-right",
    "roll2",
    "roll10",
)


@pytest.mark.parametrize("estimator", ["closed_form", "maximum_likelihood"])
def test_a_chosen_joint_type_a_noise_per_mark_and_a_named_reference_do_not_depend_on_the_order(
    tmp_path, estimator
):
    example = read_measurement_csv(EXAMPLE / "marks.csv")
    measurement = hp.Measurement(example.points, WORDS, example.parts, example.marks)
    a, b = _two_files(tmp_path, measurement_csv_text(measurement), seed=3, first=None)
    mechanism = hp.read_mechanism(EXAMPLE / "mechanism.toml")
    auto = hp.Mechanism(
        "ball_front of a type the data choose",
        tuple(
            hp.JointSpec(j.name, "auto" if j.name == "ball_front" else j.type, j.parts)
            for j in mechanism.joints
        ),
    )
    noise = NoiseModel.per_mark({("spindle", "1"): 0.04, ("front_arm", "2"): 0.01}, default_mm=0.02)
    options = {"estimator": estimator, "noise_model": noise, "reference": "rebound_5"}
    one, other = _identify(a, auto, **options), _identify(b, auto, **options)
    assert one.joint("ball_front").type_selection is not None
    assert one.reference_load_case == other.reference_load_case == "rebound_5"
    for result in (one, other):  # the reference's row (no residual there) where the file has it
        rows = np.isnan(result.parts[0].mark_residuals_mm).all(axis=1)
        assert np.flatnonzero(rows).tolist() == [result.load_cases.index("rebound_5")]
    _assert_the_same_but_for_the_order(one, other)


def test_the_suspension_lists_its_load_cases_in_the_files_order(tmp_path):
    # The joints are the same to the bit; the characteristics per load case too, in the file's order.
    # The suspension's fits run over their load cases in the file's order: their last bits follow it.
    from hardpoints import sim
    from hardpoints.io.model import read_model

    model = read_model("mcpherson")
    simulation = sim.simulate(
        model, fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0], noise_mm=0.02, seed=3
    )
    mechanism = hp.Mechanism(
        simulation.mechanism.name, simulation.mechanism.joints, suspension=model.suspension
    )
    measurement = simulation.measurement
    text = measurement_csv_text(measurement)
    a, b = _two_files(tmp_path, text, seed=4, first=measurement.reference)
    one, other = _identify(a, mechanism), _identify(b, mechanism)
    assert one.suspension is not None and other.suspension is not None
    documents = [json.loads(_document(result)[0]) for result in (one, other)]
    assert all(document.pop("suspension") is not None for document in documents)
    assert documents[0] == documents[1]  # all but the suspension: the same to the bit
    where = [one.load_cases.index(case) for case in other.load_cases]
    for key in (
        "camber_deg",
        "toe_deg",
        "wheel_centre_per_load_case_mm",
        "wheel_travel_mm",
        "half_track_change_mm",
    ):
        assert np.array_equal(
            getattr(one.suspension, key)[where], getattr(other.suspension, key), equal_nan=True
        )
    for name, curve in one.suspension.curves.items():
        assert curve is not None
        theirs = other.suspension.curves[name]
        assert theirs is not None
        assert list(theirs.load_cases) == [case for case in other.load_cases if case in curve.load_cases]
        assert theirs.slope == pytest.approx(curve.slope, rel=1e-12, abs=1e-12)


def test_other_labels_of_the_same_load_cases_change_no_bit():
    # The order of the computation is one of the data, not of the labels: a CSV and an IGES file
    # (whose load cases are numbered) of the same marks give the same joints.
    example = read_measurement_csv(EXAMPLE / "marks.csv")
    renamed = hp.Measurement(example.points, WORDS, example.parts, example.marks)
    mechanism = hp.read_mechanism(EXAMPLE / "mechanism.toml")
    for options in OPTIONS.values():
        (text, _, arrays), (other_text, _, other_arrays) = (
            _document(hp.identify(m, mechanism, **options)) for m in (example, renamed)
        )
        one, other = json.loads(text), json.loads(other_text)
        assert (one.pop("reference_load_case"), other.pop("reference_load_case")) == ("0", "static")
        assert one == other
        assert arrays.keys() == other_arrays.keys()
        for key, array in arrays.items():
            assert np.array_equal(array, other_arrays[key], equal_nan=True), key


def test_two_load_cases_with_the_same_marks_in_either_order(tmp_path):
    # Load cases with the same coordinates are not told apart by the order: the same terms either way.
    example = read_measurement_csv(EXAMPLE / "marks.csv")
    points = np.concatenate([example.points, example.points[[5]]])
    twice = hp.Measurement(points, (*example.load_cases, "5 again"), example.parts, example.marks)
    a, b = _two_files(tmp_path, measurement_csv_text(twice), seed=6, first="0")
    before = [_first_appearance(path.read_text()) for path in (a, b)]
    assert [cases.index("5") < cases.index("5 again") for cases in before] == [True, False]
    mechanism = hp.read_mechanism(EXAMPLE / "mechanism.toml")
    _assert_the_same_but_for_the_order(_identify(a, mechanism), _identify(b, mechanism))
