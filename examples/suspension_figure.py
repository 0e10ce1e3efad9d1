"""Draw the definitions of docs/suspension.md: front and side view of a left wheel and its steer axis.

    python examples/suspension_figure.py [--output docs/suspension.svg]

The wheel, the steer axis and every figure drawn are those of the built-in ``mcpherson``,
identified noise-free in the paper's 9 load cases (``hardpoints.identify``): the axis is the
identified one, the labels print its kingpin inclination, caster, scrub radius, trail and kingpin
offset with the signs of ISO 8855 (docs/suspension.md).
"""

from __future__ import annotations

import argparse
import io
from pathlib import Path

import numpy as np

import hardpoints as hp
from hardpoints import sim
from hardpoints.io import check_outputs, write_outputs
from hardpoints.io.model import read_model
from hardpoints.suspension import SuspensionCharacteristics

ROOT = Path(__file__).resolve().parents[1]


def corner() -> SuspensionCharacteristics:
    """The mcpherson's suspension characteristics, identified noise-free."""
    simulation = sim.simulate(read_model("mcpherson"), fz=[1000, 4000, 7000], rack=[-40, 0, 40])
    suspension = hp.identify(simulation.measurement, simulation.mechanism).suspension
    assert suspension is not None  # the model has a [suspension] table
    return suspension


def figure_svg(suspension: SuspensionCharacteristics) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams["text.usetex"] = False
    point = suspension.steer_axis_point_mm
    u = suspension.steer_axis_direction
    wheel = suspension.wheel_centre_mm
    patch = suspension.contact_patch_mm
    ref = suspension.reference
    radius = wheel[2] - patch[2]

    def at_height(z: float) -> np.ndarray:
        return point + u * (z - point[2]) / u[2]

    ground, top = at_height(patch[2]), at_height(wheel[2] + 1.6 * radius)
    fig, (front, side) = plt.subplots(1, 2, figsize=(10, 5.2))
    for ax, (k, label), title in (
        (front, (1, "y (mm), left"), "front view (from ahead): kingpin inclination, scrub, offset"),
        (side, (0, "x (mm), forward to the left"), "side view (from the left): caster, trail"),
    ):
        half = 0.1 * radius if k == 1 else radius  # the tyre: its width in front, its radius in side view
        ax.add_patch(plt.Rectangle((wheel[k] - half, patch[2]), 2 * half, 2 * radius, fill=False, lw=1.5))
        ax.axhline(patch[2], color="0.4", lw=1)
        ax.plot([ground[k], top[k]], [ground[2], top[2]], color="C3", lw=2, label="steer axis")
        ax.plot([wheel[k], wheel[k]], [patch[2], wheel[2] + 1.6 * radius], color="0.6", ls="--", lw=1)
        ax.plot(wheel[k], wheel[2], "ko", ms=4)
        ax.plot(patch[k], patch[2], "ks", ms=5)
        ax.plot(ground[k], ground[2], "o", color="C3", ms=5)
        ax.set_xlabel(label)
        ax.set_ylabel("z (mm), up")
        ax.set_title(title, fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlim(wheel[k] - 1.8 * radius, wheel[k] + 1.8 * radius)
        ax.set_ylim(patch[2] - 0.55 * radius, wheel[2] + 1.7 * radius)
    side.invert_xaxis()  # seen from the left: forward (+x) to the left
    notes = (
        (front, top[1], top[2], (0.03, 0.62),
         f"kingpin inclination {ref['kingpin_inclination_deg']:.2f} deg\n(positive: the top leans inboard)"),
        (front, ground[1], ground[2], (0.42, 0.2),
         f"scrub radius {ref['scrub_radius_mm']:.1f} mm\n(positive: the axis meets the ground inboard)"),
        (front, wheel[1], wheel[2], (0.55, 0.45),
         f"kingpin offset {ref['kingpin_offset_mm']:.1f} mm\nat the wheel centre"),
        (side, top[0], top[2], (0.55, 0.9),
         f"caster {ref['caster_deg']:.2f} deg\n(positive: the top leans rearward)"),
        (side, ground[0], ground[2], (0.05, 0.2),
         f"trail {ref['mechanical_trail_mm']:.1f} mm\n(positive: the axis meets the ground ahead)"),
    )  # fmt: skip
    for ax, x, z, where, text in notes:
        ax.annotate(
            text, (x, z), xytext=where, textcoords="axes fraction", fontsize=8,
            arrowprops=dict(arrowstyle="->", color="0.3", lw=0.8),
        )  # fmt: skip
    front.legend(loc="upper right", fontsize=8)
    fig.suptitle("mcpherson, identified (noise-free); square: contact patch, dot: wheel centre", fontsize=10)
    fig.tight_layout()
    buffer = io.StringIO()
    fig.savefig(buffer, format="svg", metadata={"Date": None})
    plt.close(fig)
    return buffer.getvalue()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", default=str(ROOT / "docs" / "suspension.svg"))
    args = parser.parse_args()
    suspension = corner()
    outputs = check_outputs({"--output": args.output})
    write_outputs([(outputs["--output"], figure_svg(suspension))])
    print(f"wrote {args.output}")
    for key, value in suspension.reference.items():
        print(f"  {key} = {value:.4f}")


if __name__ == "__main__":
    main()
