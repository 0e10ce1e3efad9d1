"""How far each joint of the worked example is from the truth, and whether its 95% region holds it.

    python examples/example_errors.py

Identifies ``examples/pseudo_mcpherson/marks.csv`` and compares every joint with
``truth.json`` beside it (a ``hardpoints.result/2`` truth, read with ``hardpoints.read_result``):
the location error (mm), the axis error (degrees), and whether the true centre lies inside the
joint's 95% confidence ellipsoid. The README quotes what this prints (a
test checks that the quoted figures are these).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import hardpoints as hp
from hardpoints.result import CHI2_95

FOLDER = Path(__file__).resolve().parent / "pseudo_mcpherson"


def errors() -> dict[str, dict[str, float | bool | None]]:
    """Joint name -> ``location_mm``, ``axis_deg`` (or None), ``inside_95`` (the truth in the ellipsoid)."""
    result = hp.identify(
        hp.read_measurement(FOLDER / "marks.csv"), hp.read_mechanism(FOLDER / "mechanism.toml")
    )
    truth = hp.read_result(FOLDER / "truth.json")
    out = {}
    for joint in result.joints:
        true = truth.joint(joint.name)
        gap = joint.location - true.location
        axis = None
        if true.axis is not None:
            axis = float(np.degrees(np.arccos(min(1.0, abs(float(np.dot(joint.axis, true.axis)))))))
        inside = bool(gap @ np.linalg.solve(joint.covariance_mm2, gap) <= CHI2_95[3])
        out[joint.name] = {"location_mm": float(np.linalg.norm(gap)), "axis_deg": axis, "inside_95": inside}
    return out


def summary(found: dict[str, dict[str, float | bool | None]]) -> str:
    """The README's sentence."""
    balls = [found[n]["location_mm"] for n in ("ball_front", "ball_rear", "tie_rod_outer")]
    inner, strut = found["tie_rod_inner"], found["strut"]
    front, rear = found["bushing_front"]["location_mm"], found["bushing_rear"]["location_mm"]
    inside = all(f["inside_95"] for f in found.values())
    return (
        f"ball joints {min(balls):.2f} to {max(balls):.2f} mm, tie-rod inner joint "
        f"{inner['location_mm']:.2f} mm (rack direction {inner['axis_deg']:.2g} degree), bushing centres "
        f"{front:.2f} and {rear:.2f} mm, strut top mount {strut['location_mm']:.2g} mm (axis "
        f"{strut['axis_deg']:.2g} degree), "
        + ("every one inside its 95% ellipsoid" if inside else "not every one inside its 95% ellipsoid")
    )


def main() -> None:
    found = errors()
    for name, figures in found.items():
        axis = "" if figures["axis_deg"] is None else f", axis {figures['axis_deg']:.3g} deg"
        inside = "inside" if figures["inside_95"] else "OUTSIDE"
        print(f"{name}: {figures['location_mm']:.3g} mm{axis}, the truth {inside} the 95% ellipsoid")
    print(summary(found))


if __name__ == "__main__":
    main()
