"""validation/joint_type_rates.py: the confusion table of the joint type chosen from the data.

The whole table (200 draws per case) takes about an hour of one core and is not re-run here;
``tests/test_joint_type_selection.py`` checks the rates at a smaller draw count.
"""

from __future__ import annotations

import pytest
from joint_type_rates import ALL_TYPES, false_alarm_budget, table_rows, tally_case

from hardpoints.joints import AUTO_TYPES
from hardpoints.selection import TYPE_FALSE_ALARM


@pytest.mark.parametrize(
    ("kind", "candidates", "tests"),
    [
        # a hinge is inside a sliding hinge, a universal, a ball and a sphere-on-line: 1 + 4 tests
        ("revolute", ALL_TYPES, 5),
        ("revolute", AUTO_TYPES, 4),
        ("prismatic", ALL_TYPES, 3),  # inside the sliding hinge and the sphere-on-line
        ("universal", ALL_TYPES, 3),  # inside the ball and the sphere-on-line
        ("spherical_translational", ALL_TYPES, 1),  # the most general: its model test alone
    ],
)
def test_the_false_alarm_budget_counts_the_tests_that_can_reject_the_true_type(kind, candidates, tests):
    assert false_alarm_budget(kind, candidates) == pytest.approx(tests * TYPE_FALSE_ALARM)


def test_a_type_that_is_no_candidate_has_no_promise():
    assert false_alarm_budget("spherical_translational", AUTO_TYPES) == 1.0


def test_a_few_draws_of_a_case_fill_one_row_per_joint():
    tallies = tally_case("double-wishbone", AUTO_TYPES, 1)
    assert sorted(t.true for t in tallies.values()) == sorted(
        ["revolute"] * 2 + ["spherical"] * 3 + ["spherical_translational"]
    )
    rows = table_rows(tallies, AUTO_TYPES)
    assert len(rows) == 6 and all(t.draws == 1 and not t.failed for t in tallies.values())
    assert rows[-1].startswith("double-wishbone tie_rod_inner") and rows[-1].endswith("(no candidate)")
