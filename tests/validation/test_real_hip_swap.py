"""hardpoints on public real data: the whole right-hip trial of biobuddy, where two thigh markers
swap labels after frame 740 (``validation/real_hip_swap.py``; the extract's source and licence in
``tests/fixtures/realdata/README.md``). Skipped, saying so, where the extract is not found.

The truths are not the code's output: the swap's frames found in plain numpy (which labelling keeps
the markers' distances to the thigh's others), and the same trial with the two markers exchanged
back by hand, which has no swap to find.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from figures import assert_figures_agree, docs_block
from real_hip_swap import WHOLE, exchanged, figures, undone
from real_trials import find_extract, load

import hardpoints as hp

ROOT = Path(__file__).resolve().parents[2]
DATA = find_extract(WHOLE)
pytestmark = pytest.mark.skipif(
    DATA is None,
    reason="the whole-trial extract was not found (tests/fixtures/realdata/README.md says how to make it)",
)


@pytest.fixture(scope="module")
def trial() -> tuple[hp.Measurement, hp.Mechanism]:
    assert DATA is not None
    return load(WHOLE, DATA)


def test_the_swap_is_named_with_the_frames_it_holds(trial):
    measurement, mechanism = trial
    where = exchanged(measurement)
    labels = np.asarray(measurement.load_cases)[where]
    # one run to the end of the trial, over most of it (biobuddy's example stops before it)
    assert where[-1] and np.all(np.diff(np.flatnonzero(where)) == 1) and where.mean() > 0.5
    result = hp.identify(measurement, mechanism)
    swaps = [w for w in result.warnings if "are swapped" in w]
    assert swaps == [
        "mark 'RLFE' of part 'thigh' and mark 'RMFE' of part 'thigh' are swapped (each lies where the other "
        f"should) in load cases '{labels[0]}' to '{labels[-1]}' ({len(labels)} load cases): exchanged back "
        "there"
    ]


@pytest.mark.parametrize("estimator", ["maximum_likelihood", "closed_form"])
def test_the_hip_is_that_of_the_trial_with_the_swap_undone_by_hand(trial, estimator):
    """Issue 18's aim: within 1 mm. The screening exchanges the marks back and screens the trial as
    exchanged, so the two trials' marks and the joints are the same (to rounding)."""
    measurement, mechanism = trial
    by_hand = undone(measurement, exchanged(measurement))
    a = hp.identify(measurement, mechanism, estimator=estimator)
    b = hp.identify(by_hand, mechanism, estimator=estimator)
    left_out = [[w for w in r.warnings if "left out of" in w] for r in (a, b)]
    assert left_out[0] == left_out[1] and left_out[0]  # the same bad marks told
    assert np.linalg.norm(a.joints[0].location - b.joints[0].location) < 1e-6
    if estimator == "maximum_likelihood":
        for pa, pb in zip(a.joints[0].in_part_frames, b.joints[0].in_part_frames, strict=True):
            assert np.linalg.norm(pa.location - pb.location) < 1e-6


def test_docs_quote_the_figures():
    """docs/validation.md quotes what validation/real_hip_swap.py prints (its counts exactly; the
    centres to 0.05 mm)."""
    assert DATA is not None
    text = (ROOT / "docs" / "validation.md").read_text()
    shown = docs_block(text, "## Public real data: the whole hip trial, with a label swap")
    assert_figures_agree(shown, figures(DATA), rtol=0.0, atol=0.05)
