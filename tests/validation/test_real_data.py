"""hardpoints on public real data: biobuddy's right-hip functional trial (skin markers).

The data and the figures come from ``validation/real_hip.py`` (its docstring says what the extract
holds; ``tests/fixtures/realdata/README.md`` its source and licence). The extract may not be
committed to this tree (data brought in from another repository are kept only in the project's
``shared/`` folder), so the tests are skipped, saying so, where it is not found
(:func:`real_trials.find_extract`). Every 5th of the 499 frames is used, to keep it fast.

The truths here are not the code's earlier output: a move with the reference frame (none for an
estimator that has no privileged frame, whatever the data), a second method written here in
plain numpy (SCoRE; a rigid fit's residual for the noise), and the data's own split-half
reproducibility as the margin of the comparison.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from figures import assert_figures_agree, docs_block
from real_hip import TRIAL, figures, score_gap, split_half
from real_trials import find_extract, largest_move, load, reference_moves, rigid_misfit, segment_points

import hardpoints as hp
from hardpoints.likelihood._solver import CONVERGENCE

ROOT = Path(__file__).resolve().parents[2]
DATA = find_extract(TRIAL)
pytestmark = pytest.mark.skipif(
    DATA is None,
    reason="the real-data extract was not found (tests/fixtures/realdata/README.md says how to make it)",
)


@pytest.fixture(scope="module")
def trial() -> tuple[hp.Measurement, hp.Mechanism]:
    assert DATA is not None
    return load(TRIAL, DATA)


@pytest.fixture(scope="module")
def ml(trial) -> hp.JointResult:
    measurement, mechanism = trial
    return hp.identify(measurement, mechanism, estimator="maximum_likelihood").joints[0]


def test_reference_independence(trial, ml):
    """Six reference frames: the ML centre in each part's frame moves by no more than where its
    iterations stop (each within CONVERGENCE of its sigma of the same minimum: the likelihood takes
    no frame as exact, a thigh mark wrong in the first frame included), and by under 1/20 of what
    the closed form's centre moves (which takes the reference's marks as exact, and moves by tens of
    mm on skin markers)."""
    moves = reference_moves(TRIAL, *trial)
    sigma = np.array([part.sigma_mm[0] for part in ml.in_part_frames])
    ml_move = largest_move(moves["maximum_likelihood"].locations)
    closed_move = largest_move(moves["closed_form"].locations)
    assert np.all(ml_move < 2 * CONVERGENCE * sigma), (ml_move, sigma)
    assert np.all(ml_move < closed_move / 20), (ml_move, closed_move)


def test_score_agrees_within_the_split_half_error(trial, ml):
    """SCoRE (numpy, in the test's module) and the ML centre agree within the two methods' combined
    error, measured by each one's split-half reproducibility (not by the noise model, which the
    skin's motion breaks: see the model test)."""
    measurement, mechanism = trial
    gap, score_rms = score_gap(measurement, ml)
    halves = split_half(measurement, mechanism)
    combined = np.hypot(halves["score"], halves["maximum_likelihood"]) / 2
    assert gap < combined, (gap, halves)
    # and SCoRE's own misfit says the same size of model error: the centre's two images disagree
    assert 2.0 < score_rms < 20.0


def test_model_test_and_noise_say_skin_markers_are_not_rigid(trial, ml):
    """The marks are skin markers: the ball joint of rigid parts is rejected at the 1e-3 false
    alarm rate, and the noise estimate is that of the segments' own rigid misfit (a plain numpy
    rigid fit of each segment: within 25%), about a millimetre or two, not a camera's 0.1 mm."""
    measurement, mechanism = trial
    result = hp.identify(measurement, mechanism, estimator="maximum_likelihood")
    assert ml.model_test is not None
    assert ml.model_test.rejected and ml.model_test.p_value < 1e-3
    ssr, dof = 0.0, 0
    for part in TRIAL.parts:
        part_ssr, part_dof = rigid_misfit(segment_points(TRIAL, measurement, part))
        ssr, dof = ssr + part_ssr, dof + part_dof
    rigid_sigma = np.sqrt(ssr / dof)
    assert 0.75 * rigid_sigma < result.noise_mm < 1.25 * rigid_sigma, (result.noise_mm, rigid_sigma)
    assert 0.5 < result.noise_mm < 5.0


def test_docs_quote_the_figures():
    """docs/validation.md quotes the lines validation/real_hip.py prints, to the method's precision
    (an iterative solver; 2% and 0.05 mm)."""
    assert DATA is not None
    printed = figures(DATA)
    text = (ROOT / "docs" / "validation.md").read_text()
    shown = docs_block(text, "## Public real data: a hip functional trial")
    assert_figures_agree(shown, printed, rtol=0.02, atol=0.05)
