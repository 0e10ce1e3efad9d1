"""How often each candidate joint type is chosen from the data, per true type: the confusion table.

    python validation/joint_type_rates.py [--draws N] [--candidates auto|all] [CASE ...]

Each case is a true joint type and a motion, measured at :data:`NOISE_MM` and identified with the
type left to the data (:mod:`hardpoints.selection`), ``--draws`` noise draws (200 by default):

- ``revolute`` ... ``spherical_translational``: an exact construction of
  :func:`hardpoints.testing.two_part_scene` (9 load cases, 4 marks a part, S1 moved as a car body
  is and the CMM re-placed; S2 turned through all the type's freedoms by up to 10 degrees and slid
  by up to 40 mm), the motion that tells each type;
- ``ball-two-freedoms``: a ball joint turned about two directions only, by up to 1 degree
  (:func:`hardpoints.testing.ball_turned_in_a_plane`), which a universal joint fits as well: the
  motion cannot tell, and the more general type must be reported with the note that says so;
- ``double-wishbone``: every joint of the simulator's double wishbone (``hardpoints.sim``) in the
  9 load cases ``fz`` 1000, 4000, 7000 N by ``rack`` -30, 0, 30 mm (bump turns the wishbones by a
  few degrees; the rack slides the inner tie-rod joint): its two pivots (revolute), its three ball
  joints (the two of the upright moved only by bump and steer: two freedoms), its inner tie-rod
  joint (a ball on the rack: spherical_translational).

The candidates are the six ideal types (``--candidates all``, the default) or the four of ``type =
"auto"``. Per case the table prints how often each candidate is chosen, how often the result says
the motion cannot tell, how often a candidate's fit failed with a message (a
:class:`hardpoints.errors.HardpointsError`; any other exception is a bug and stops the run), and
what the rule promises: where the motion tells, the true type at least ``1 - alpha`` of the
draws, ``alpha`` the sum of the levels of the tests that can reject it (its model test and one
nested test per more general candidate, each at :data:`hardpoints.selection.TYPE_FALSE_ALARM`:
Bonferroni's bound); where it cannot, the more general type with the note. ``docs/design.md``
("The joint type from the data") quotes its output at 50 and 25 draws; the default run takes
about an hour of one core, so CI does not re-run it (``tests/test_joint_type_selection.py``
checks the rates at a smaller draw count, with binomial tolerances).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import cast

import numpy as np

import hardpoints as hp
from hardpoints.errors import HardpointsError
from hardpoints.io import read_model
from hardpoints.joints import AUTO_TYPES, JOINT_TYPES
from hardpoints.mechanism import JointSpec, Mechanism
from hardpoints.selection import TYPE_FALSE_ALARM
from hardpoints.sim import simulate
from hardpoints.testing import ball_turned_in_a_plane, two_part_scene

#: Mark noise of every case, mm (1-sigma per coordinate), given to the identification.
NOISE_MM = 0.02

#: The six ideal types, simplest first (the candidates of ``--candidates all``).
ALL_TYPES = ("revolute", "prismatic", "cylindrical", "universal", "spherical", "spherical_translational")

#: The exact constructions, one per true type.
EXACT_CASES = ALL_TYPES

#: The simulator's model and load cases.
SIMULATOR_MODEL = "double-wishbone"
SIMULATOR_FZ = (1000.0, 4000.0, 7000.0)
SIMULATOR_RACK = (-30.0, 0.0, 30.0)

__all__ = [
    "NOISE_MM",
    "ALL_TYPES",
    "Tally",
    "candidates_of",
    "false_alarm_budget",
    "general_types",
    "exact_draw",
    "ball_draw",
    "simulator_draws",
    "tally_case",
    "table_head",
    "table_rows",
    "knee_lines",
    "main",
]


def candidates_of(choice: str) -> tuple[str, ...]:
    """The candidate list of ``--candidates`` (``"all"``: :data:`ALL_TYPES`; ``"auto"``:
    :data:`hardpoints.joints.AUTO_TYPES`)."""
    return ALL_TYPES if choice == "all" else AUTO_TYPES


def general_types(true: str, candidates: tuple[str, ...]) -> list[str]:
    """The candidates that include every motion of ``true`` (each a nested test that can reject it)."""
    return [g for g in candidates if JOINT_TYPES[true].undefined_inside(g) is not None]


def false_alarm_budget(true: str, candidates: tuple[str, ...], level: float = TYPE_FALSE_ALARM) -> float:
    """``alpha``: the sum of the levels of the tests that can reject a true type among
    ``candidates`` (its model test and one nested test per more general candidate), Bonferroni's
    bound on the rate at which the true type is rejected; 1 if it is no candidate."""
    if true not in candidates:
        return 1.0
    return level * (1 + len(general_types(true, candidates)))


@dataclass
class Tally:
    """One case's outcomes over its draws.

    Attributes
    ----------
    true : str
        The true type.
    chosen : Counter
        Chosen type -> draws.
    cannot_tell : int
        Draws whose result says the motion cannot tell.
    failed : Counter
        A failure's message (its first 80 characters) -> draws.
    draws : int
    seconds : float
    """

    true: str
    chosen: Counter = field(default_factory=Counter)
    cannot_tell: int = 0
    failed: Counter = field(default_factory=Counter)
    draws: int = 0
    seconds: float = 0.0

    def add(self, joint: hp.JointResult) -> None:
        selection = joint.type_selection
        assert selection is not None
        self.chosen[selection.chosen] += 1
        self.cannot_tell += selection.cannot_tell is not None
        self.draws += 1


# A draw: the measurement, its mechanism (the types left to the data) and each joint's true type.
Draw = tuple[hp.Measurement, Mechanism, dict[str, str]]


def _candidates_type(candidates: tuple[str, ...]) -> str:
    """``candidates`` as :class:`~hardpoints.mechanism.JointSpec` takes a list of candidate types
    (its ``type`` is annotated ``str``, and takes a sequence of them too)."""
    return cast(str, list(candidates))


def _left_to_the_data(mechanism: Mechanism, candidates: tuple[str, ...]) -> Mechanism:
    joints = tuple(
        JointSpec(j.name, _candidates_type(candidates), j.parts, j.guess) for j in mechanism.joints
    )
    return Mechanism(mechanism.name, joints)


def exact_draw(kind: str, candidates: tuple[str, ...], rng: np.random.Generator) -> Draw:
    """An exact construction of the true type ``kind`` (:func:`hardpoints.testing.two_part_scene`)."""
    measurement, mechanism, _ = two_part_scene(kind, rng, noise_mm=NOISE_MM)
    return measurement, _left_to_the_data(mechanism, candidates), {"joint": kind}


def ball_draw(candidates: tuple[str, ...], rng: np.random.Generator) -> Draw:
    """A ball joint turned in two freedoms (:func:`hardpoints.testing.ball_turned_in_a_plane`)."""
    measurement, _, _ = ball_turned_in_a_plane(rng, noise_mm=NOISE_MM)
    joint = JointSpec("joint", _candidates_type(candidates), ("s1", "s2"))
    mechanism = Mechanism("ball, two freedoms", (joint,))
    return measurement, mechanism, {"joint": "spherical"}


def simulator_draws(candidates: tuple[str, ...], rng: np.random.Generator) -> Draw:
    """The simulator's double wishbone (:data:`SIMULATOR_MODEL`), every joint left to the data."""
    model = read_model(SIMULATOR_MODEL)
    seed = int(rng.integers(2**31))
    simulation = simulate(model, fz=SIMULATOR_FZ, rack=SIMULATOR_RACK, noise_mm=NOISE_MM, seed=seed)
    truth = {j.name: j.type for j in simulation.mechanism.joints}
    return simulation.measurement, _left_to_the_data(simulation.mechanism, candidates), truth


def _case_draw(case: str, candidates: tuple[str, ...]) -> Callable[[np.random.Generator], Draw]:
    if case == "ball-two-freedoms":
        return lambda rng: ball_draw(candidates, rng)
    if case == SIMULATOR_MODEL:
        return lambda rng: simulator_draws(candidates, rng)
    if case in EXACT_CASES:
        return lambda rng: exact_draw(case, candidates, rng)
    known = ", ".join((*EXACT_CASES, "ball-two-freedoms", SIMULATOR_MODEL))
    raise SystemExit(f"unknown case {case!r}; the cases are {known}")


def tally_case(
    case: str,
    candidates: tuple[str, ...],
    draws: int,
    seed: int = 2026,
    every: int = 0,
) -> dict[str, Tally]:
    """Per joint of the case (named ``case`` for a one-joint scene, ``case joint`` for the
    simulator's), its :class:`Tally` over ``draws`` draws; with ``every`` > 0 the rows so far are
    printed after every ``every`` draws (a long run's interim figures)."""
    make = _case_draw(case, candidates)
    rng = np.random.default_rng(seed)
    tallies: dict[str, Tally] = {}
    start = time.perf_counter()
    for draw in range(draws):
        measurement, mechanism, truth = make(rng)
        for name, row in _rows(case, truth):
            tallies.setdefault(row, Tally(truth[name]))
        try:
            result = hp.identify(
                measurement, mechanism, estimator="maximum_likelihood", noise_mm=NOISE_MM,
                uncertainty="none", seed=draw,
            )  # fmt: skip
        except HardpointsError as error:  # a clear message: counted against every joint of the draw
            for _, row in _rows(case, truth):
                tallies[row].failed[str(error)[:80]] += 1
                tallies[row].draws += 1
            continue
        by_name = {j.name: j for j in result.joints}
        for name, row in _rows(case, truth):
            tallies[row].add(by_name[name])
        if every and (draw + 1) % every == 0 and draw + 1 < draws:
            print(f"after {draw + 1} draws:", flush=True)
            for line in table_rows(tallies, candidates):
                print(line, flush=True)
    seconds = time.perf_counter() - start
    for t in tallies.values():
        t.seconds = seconds / len(tallies)
    return tallies


def _rows(case: str, truth: dict[str, str]) -> Iterator[tuple[str, str]]:
    for name in truth:
        yield name, case if len(truth) == 1 else f"{case} {name}"


def _short(kind: str) -> str:
    return {"spherical_translational": "sph_transl"}.get(kind, kind)


#: Width of the table's case column.
CASE_WIDTH = 32


def table_head(candidates: tuple[str, ...]) -> str:
    """The confusion table's head line (:func:`table_rows`)."""
    head = f"{'case (true type)':<{CASE_WIDTH + 12}}" + "".join(f"{_short(c):>12}" for c in candidates)
    return head + f"{'cannot tell':>12}{'failed':>8}  the rule: true type at least"


def table_rows(tallies: dict[str, Tally], candidates: tuple[str, ...]) -> list[str]:
    """The confusion table's rows: per row, the share of draws each candidate is chosen, the share
    that says the motion cannot tell, the failures (with their messages), and the rule's promise
    (see the module docstring)."""
    lines = []
    for row, t in tallies.items():
        shares = "".join(f"{t.chosen[c] / t.draws:12.1%}" for c in candidates)
        alpha = false_alarm_budget(t.true, candidates)
        promise = f"{1 - alpha:.0%}" if alpha < 1 else "(no candidate)"
        failed = sum(t.failed.values())
        lines.append(
            f"{row:<{CASE_WIDTH}}{'(' + _short(t.true) + ')':<12}{shares}"
            f"{t.cannot_tell / t.draws:12.1%}{failed:8d}  {promise}"
        )
        lines += [f"    failed {n}: {message}" for message, n in t.failed.items()]
    return lines


#: The mark noises (mm) the knee trial is identified with in :func:`knee_lines`, beside its noise
#: estimated: from below the segments' own rigid misfit to above it.
KNEE_NOISES_MM = (0.4, 0.7, 0.985, 1.08, 1.3, 1.6)


def knee_lines(path: str | None = None) -> list[str]:
    """The joint type the skin-marker knee trial (``validation/real_knee.py``) chooses, with its noise
    estimated and given at each of :data:`KNEE_NOISES_MM`: per run the chosen type, each candidate's
    p-value, the marks the screening leaves out, and whether the motion cannot tell."""
    from pathlib import Path

    import real_knee
    from real_trials import find_extract, load, mechanism_of

    extract = Path(path) if path else find_extract(real_knee.TRIAL)
    if extract is None:
        return ["the knee extract was not found (tests/fixtures/realdata/README.md says how to make it)"]
    measurement, _ = load(real_knee.TRIAL, extract)
    mechanism = mechanism_of(real_knee.TRIAL, real_knee.CANDIDATES)
    lines = [f"knee trial, type among {', '.join(real_knee.CANDIDATES)}:"]
    for noise in (None, *KNEE_NOISES_MM):
        try:
            result = hp.identify(
                measurement, mechanism, estimator="maximum_likelihood", uncertainty="none", noise_mm=noise
            )
        except HardpointsError as error:
            lines.append(f"  noise {noise} mm: {error}")
            continue
        joint = next(j for j in result.joints if j.name == real_knee.TRIAL.joint)
        selection = joint.type_selection
        assert selection is not None
        label = "estimated" if noise is None else f"{noise:g} mm"
        p = ", ".join(f"{c.type} {c.p_value:.2g}" for c in selection.candidates)
        every = all(c.rejected for c in selection.candidates)
        lines.append(
            f"  noise {label:<9}: {selection.chosen}{' (every candidate rejected)' if every else ''}; "
            f"p {p}; {len(result.outliers)} marks screened out; the free rigid fits show "
            f"{_free_fits_noise_mm(joint, result.noise_mm, noise is not None):.3g} mm; "
            f"cannot tell: {'yes' if selection.cannot_tell else 'no'}"
        )
    return lines


def _free_fits_noise_mm(joint: hp.JointResult, sigma_mm: float, given: bool) -> float:
    """The noise (mm, per coordinate) the free rigid fits of the joint's two parts show,
    ``sigma_mm sqrt(cost_free / dof_free)`` (``sigma_mm`` the noise the fits were weighed with),
    from the chosen type's model test: with the noise given, ``cost_free = cost - statistic``; with
    it estimated, the F statistic is ``((cost - cost_free) / dof) / (cost_free / dof_free)``, so
    ``cost_free / dof_free = cost / (dof_free + dof F)``."""
    selection, test = joint.type_selection, joint.model_test
    assert selection is not None and test is not None
    cost = next(c for c in selection.candidates if c.type == selection.chosen).cost
    per_dof = (
        (cost - test.statistic) / test.dof_free
        if given
        else cost / (test.dof_free + test.dof * test.statistic)
    )
    return float(sigma_mm * np.sqrt(per_dof))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cases", nargs="*", default=[*EXACT_CASES, "ball-two-freedoms", SIMULATOR_MODEL])
    parser.add_argument("--draws", type=int, default=200)
    parser.add_argument("--candidates", choices=("all", "auto"), default="all")
    parser.add_argument("--every", type=int, default=0, help="print the rows so far every N draws")
    parser.add_argument(
        "--knee",
        nargs="?",
        const="",
        default=None,
        metavar="EXTRACT",
        help="print the knee trial's choice at several given noises instead",
    )
    args = parser.parse_args(argv)
    if args.knee is not None:
        for line in knee_lines(args.knee or None):
            print(line)
        return 0
    candidates = candidates_of(args.candidates)
    print(
        f"{args.draws} draws per case, noise {NOISE_MM} mm given, candidates {', '.join(candidates)}; "
        f"each test at {TYPE_FALSE_ALARM:g}"
    )
    print(table_head(candidates), flush=True)
    for case in args.cases:
        for line in table_rows(tally_case(case, candidates, args.draws, every=args.every), candidates):
            print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
