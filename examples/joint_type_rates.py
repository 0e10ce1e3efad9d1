"""How often the joint type chosen from the data (``type = "auto"``) is the true one.

On two-part scenes (:func:`hardpoints.testing.two_part_scene`: 9 load cases, 4 marks a part, the
parts and the CMM moved between load cases) at 0.02 mm noise, with each true ideal type moved
through all its freedoms (turns up to 10 degrees, slides up to 40 mm), and a ball joint moved in
two freedoms by turns up to 1 degree (where a universal joint fits as well: "cannot tell"); each
identified with ``type = "auto"`` and the noise given. Prints, per case, how often each type is
chosen, how often the motion "cannot tell", and the run time. docs/design.md quotes it.

    python examples/joint_type_rates.py [draws] [case ...]
"""

from __future__ import annotations

import sys
import time

import numpy as np

import hardpoints as hp
from hardpoints.mechanism import JointSpec, Mechanism
from hardpoints.testing import ball_turned_in_a_plane, two_part_scene

NOISE_MM = 0.02


def auto(mechanism: Mechanism) -> Mechanism:
    spec = mechanism.joints[0]
    return Mechanism(mechanism.name, (JointSpec(spec.name, "auto", spec.parts),))


def ball_two_freedoms(rng: np.random.Generator) -> tuple[hp.Measurement, Mechanism]:
    """A ball joint turned in two freedoms by turns up to 1 degree
    (:func:`hardpoints.testing.ball_turned_in_a_plane`), its type left to the data."""
    measurement, _, _ = ball_turned_in_a_plane(rng, noise_mm=NOISE_MM)
    return measurement, Mechanism("ball, two freedoms", (JointSpec("joint", "auto", ("s1", "s2")),))


def scene(case: str, rng: np.random.Generator):
    if case == "ball-two-freedoms":
        return ball_two_freedoms(rng)
    measurement, mechanism, _ = two_part_scene(case, rng, noise_mm=NOISE_MM)
    return measurement, auto(mechanism)


def rates(case: str, draws: int, seed: int = 2026) -> tuple[dict[str, int], int, float]:
    rng = np.random.default_rng(seed)
    chosen: dict[str, int] = {}
    cannot_tell = 0
    start = time.perf_counter()
    for _ in range(draws):
        measurement, mechanism = scene(case, rng)
        result = hp.identify(
            measurement, mechanism, estimator="maximum_likelihood", noise_mm=NOISE_MM, uncertainty="none"
        )
        selection = result.joints[0].type_selection
        chosen[selection.chosen] = chosen.get(selection.chosen, 0) + 1
        cannot_tell += selection.cannot_tell is not None
    return chosen, cannot_tell, time.perf_counter() - start


def main(argv: list[str]) -> None:
    draws = int(argv[0]) if argv else 200
    cases = argv[1:] or ["revolute", "cylindrical", "universal", "spherical", "ball-two-freedoms"]
    print(f'{draws} draws per case, noise {NOISE_MM} mm, type = "auto"')
    for case in cases:
        chosen, cannot_tell, seconds = rates(case, draws)
        shown = ", ".join(f"{k} {v / draws:.1%}" for k, v in sorted(chosen.items(), key=lambda kv: -kv[1]))
        print(f"{case:18s} chosen: {shown}; cannot tell {cannot_tell / draws:.1%}; {seconds:.0f} s")


if __name__ == "__main__":
    main(sys.argv[1:])
