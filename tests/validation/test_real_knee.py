"""hardpoints on public real data: biobuddy's right-knee functional trial (skin markers).

The data and the figures come from ``validation/real_knee.py`` (its docstring says what the extract
holds; ``tests/fixtures/realdata/README.md`` its source and licence). The extract may not be
committed to this tree (data brought in from another repository are kept only in the project's
``shared/`` folder), so the tests on it are skipped, saying so, where it is not found
(:func:`real_trials.find_extract`). Every 5th of the 522 frames is used, to keep it fast.

The truths here are not the code's earlier output: a move with the reference frame (none for an
estimator that has no privileged frame, whatever the data), a second method written in plain numpy
(SARA, itself checked first on an exact hinge), the relative rotations' own spread (numpy), and
the data's own split-half reproducibility as the margin of the comparison.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from figures import assert_figures_agree, docs_block
from real_knee import (
    LOWER_BOUND,
    TRIAL,
    apart,
    compare,
    figures,
    lines_of,
    rotation_spread,
    sara,
    type_choice,
)
from real_trials import (
    find_extract,
    in_part_sigma,
    landmarks,
    largest_move,
    largest_turn,
    line_angle_deg,
    load,
    mechanism_of,
    reference_moves,
    segment_points,
)
from scipy.spatial.transform import Rotation

import hardpoints as hp
from hardpoints.likelihood import part_frame

ROOT = Path(__file__).resolve().parents[2]
DATA = find_extract(TRIAL)
needs_data = pytest.mark.skipif(
    DATA is None,
    reason="the real-data extract was not found (tests/fixtures/realdata/README.md says how to make it)",
)


# ------------------------------------------------------------------------------ an exact hinge
def _hinge(noise_mm: float, seed: int = 7) -> tuple[hp.Measurement, np.ndarray, dict[str, np.ndarray]]:
    """A thigh and a shank (the trial's markers) joined by an exact hinge, moved through 40 frames.

    Returns the measurement, the epicondyles (L, 2, 3) (two points of the axis, 50 mm either side
    of the knee centre) and the truth in the thigh's own frame (``part_frame`` of its true shape):
    ``axis``, ``centre``.
    """
    rng = np.random.default_rng(seed)
    n_frames = 40
    thigh = rng.normal(scale=60.0, size=(len(TRIAL.segments["thigh"]), 3)) + [0.0, 0.0, 250.0]
    shank = rng.normal(scale=60.0, size=(len(TRIAL.segments["shank"]), 3)) + [0.0, 0.0, -200.0]
    axis = np.array([0.1, 0.98, 0.05]) / np.linalg.norm([0.1, 0.98, 0.05])
    centre = np.array([5.0, -3.0, 2.0])
    epicondyles = centre + np.outer([50.0, -50.0], axis)
    flexion = Rotation.from_rotvec(np.outer(np.linspace(0.0, np.radians(90.0), n_frames), axis)).as_matrix()
    shank_in_thigh = np.einsum("lij,mj->lmi", flexion, shank - centre) + centre
    poses = Rotation.random(n_frames, random_state=seed).as_matrix()
    shifts = rng.normal(scale=300.0, size=(n_frames, 3))

    def world(x: np.ndarray) -> np.ndarray:
        """(L, M, 3): marks ``x`` (M, 3) or (L, M, 3) in the thigh's frame, in the world's."""
        per_frame = np.broadcast_to(x, (n_frames, *x.shape[-2:]))
        return np.einsum("lij,lmj->lmi", poses, per_frame) + shifts[:, None]

    points = np.full((n_frames, 2, len(shank), 3), np.nan)
    points[:, 0, : len(thigh)] = world(thigh)
    points[:, 1] = world(shank_in_thigh)
    points += rng.normal(scale=noise_mm, size=points.shape)
    measurement = hp.Measurement(
        points,
        tuple(str(k + 1) for k in range(n_frames)),
        TRIAL.parts,
        tuple(TRIAL.segments[part] for part in TRIAL.parts),
    )
    origin, frame = part_frame(thigh)
    truth = {"axis": frame.T @ axis, "centre": frame.T @ (centre - origin)}
    return measurement, world(epicondyles), truth


def test_sara_finds_an_exact_hinge():
    """Without noise SARA's axis is the true axis and its point lies on it, in the thigh's shape
    frame (its markers in the first frame, about their centroid), and its two images coincide."""
    measurement, epicondyles, _ = _hinge(noise_mm=0.0)
    thigh, shank = (segment_points(TRIAL, measurement, part) for part in TRIAL.parts)
    found = sara(thigh, shank)
    # the truth in that shape frame: the axis through the epicondyles (on it) in the first frame
    true_axis = epicondyles[0, 0] - epicondyles[0, 1]
    true_axis /= np.linalg.norm(true_axis)
    true_point = epicondyles[0].mean(axis=0) - thigh[0].mean(axis=0)
    # 1e-5 deg: an angle from arccos near 1 resolves sqrt(2 eps) rad, about 1e-6 deg
    assert line_angle_deg(found.axis_1, true_axis) < 1e-5
    off = found.point_1 - true_point
    assert np.linalg.norm(off - np.dot(off, true_axis) * true_axis) < 1e-6
    assert found.rms_deg < 1e-5


def test_sara_and_the_ml_agree_on_an_exact_hinge_in_the_thigh_frame():
    """With 0.01 mm of noise, SARA's axis and the maximum likelihood's, each in the thigh's own
    frame as :func:`real_knee.lines_of` puts them, are the true axis there (to the noise: about
    1e-4 rad over markers 60 mm apart), and the knee centre found from the epicondyles is the true
    centre: the comparison's frames are the same frame."""
    measurement, epicondyles, truth = _hinge(noise_mm=0.01)
    mechanism = mechanism_of(TRIAL, "revolute")
    lines = lines_of(measurement, mechanism, epicondyles, list(range(len(measurement.load_cases))))
    for axis, point in ((lines.sara_axis, lines.sara_point), (lines.ml_axis, lines.ml_point)):
        deg, mm = apart((axis, point), (truth["axis"], truth["centre"]), truth["centre"])
        assert deg < 0.05 and mm < 0.05, (deg, mm)
    assert np.linalg.norm(lines.centre - truth["centre"]) < 0.05


# ------------------------------------------------------------------------------ the real trial
@pytest.fixture(scope="module")
def trial() -> tuple[hp.Measurement, hp.Mechanism]:
    assert DATA is not None
    return load(TRIAL, DATA)


@pytest.fixture(scope="module")
def ml(trial) -> tuple[hp.Result, hp.JointResult]:
    measurement, mechanism = trial
    result = hp.identify(measurement, mechanism, estimator="maximum_likelihood")
    return result, result.joints[0]


@needs_data
def test_reference_independence(trial, ml):
    """Six reference frames: the ML axis in each part's frame turns by under a tenth of its
    1-sigma and its point moves by under a tenth of its 1-sigma there, and both by under 1/100 of
    what the closed form's do (which takes the reference's marks as exact: on skin markers its axis
    turns by degrees, issue 18's 5.1)."""
    _, joint = ml
    moves = reference_moves(TRIAL, *trial)
    ml_runs, closed_runs = moves["maximum_likelihood"], moves["closed_form"]
    assert ml_runs.axes is not None and closed_runs.axes is not None
    ml_turn, closed_turn = largest_turn(ml_runs.axes), largest_turn(closed_runs.axes)
    ml_move, closed_move = largest_move(ml_runs.locations), largest_move(closed_runs.locations)
    assert np.all(ml_turn < 0.1 * joint.axis_sigma_deg), (ml_turn, joint.axis_sigma_deg)
    assert np.all(ml_move < 0.1 * in_part_sigma(joint)), (ml_move, in_part_sigma(joint))
    assert np.all(ml_turn < closed_turn / 100), (ml_turn, closed_turn)
    assert np.all(ml_move < closed_move / 100), (ml_move, closed_move)


@needs_data
def test_sara_agrees_within_the_split_half_error(trial):
    """SARA (numpy, in the script) and the ML axis, in the thigh's frame, agree within the two
    methods' combined error measured by each one's split-half reproducibility (not by the noise
    model, which the skin's motion breaks: see the model test): in direction, and in position at
    the knee centre (the epicondyles' midpoint)."""
    measurement, mechanism = trial
    assert DATA is not None
    c = compare(measurement, mechanism, landmarks(TRIAL, DATA))
    margin = c.margin()
    assert c.gap[0] < margin[0], (c.gap, c.halves)
    assert c.gap[1] < margin[1], (c.gap, c.halves)


@needs_data
def test_the_hinge_misfit_is_flagged(ml):
    """A knee is no ideal hinge and skin moves over bone: the revolute's model test rejects it at
    the 1e-3 false-alarm rate, and the result says its 95% region is a lower bound (a note and a
    warning)."""
    result, joint = ml
    assert joint.model_test is not None
    assert joint.model_test.rejected and joint.model_test.p_value < 1e-3
    assert any(LOWER_BOUND in note for note in joint.notes)
    assert any(LOWER_BOUND in warning and repr(TRIAL.joint) in warning for warning in result.warnings)


@needs_data
def test_the_data_choose_a_joint_with_a_second_rotation(trial):
    """The rotations of the shank seen from the thigh (plain numpy: rigid fits, rotation vectors,
    :func:`real_knee.rotation_spread`) have a second direction whose RMS turn is over 3 times the
    third's: a hinge cannot make that motion. The type chosen from the data among revolute,
    cylindrical, universal and spherical rejects both one-rotation types, chooses one with more
    rotations, counts the same 2 directions, and its notes say its region is a lower bound exactly
    when its model test rejects it."""
    measurement, _ = trial
    spread = rotation_spread(measurement)
    assert spread[1] > 3 * spread[2], spread
    joint = type_choice(measurement)
    selection = joint.type_selection
    assert selection is not None and joint.model_test is not None
    verdicts = {candidate.type: candidate.rejected for candidate in selection.candidates}
    assert verdicts["revolute"] and verdicts["cylindrical"]
    assert selection.chosen in ("universal", "spherical")
    assert selection.rotation_directions == 2
    assert any(LOWER_BOUND in note for note in joint.notes) == joint.model_test.rejected


@needs_data
def test_docs_quote_the_figures():
    """docs/validation.md quotes the lines validation/real_knee.py prints, to the method's precision
    (an iterative solver; 2% and 0.05)."""
    assert DATA is not None
    printed = figures(DATA)
    text = (ROOT / "docs" / "validation.md").read_text()
    shown = docs_block(text, "## Public real data: a knee functional trial")
    assert_figures_agree(shown, printed, rtol=0.02, atol=0.05)
