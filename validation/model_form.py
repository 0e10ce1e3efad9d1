"""Why hardpoints' simulator and Exudyn put the corner's marks apart, element by element (issue 19).

    python validation/model_form.py

The built-in ``mcpherson`` solved by hardpoints' simulator and the same corner built and solved by
Exudyn (``validation/exudyn_corner.py``, the same design numbers), in the paper's 9 load cases. Three
tables:

1. **The floor, one element switched at a time**: per moving part, the largest distance (mm)
   between a mark as the two engines put it. A row makes one element the same in both engines
   (hardpoints' bushing law, one bushing at a time, or Exudyn's rod spin): where the floor drops,
   that element was the difference.
2. **The bushings' deflections at Exudyn's poses**: Exudyn's connector outputs (``Rotation``, the
   rotation vector, and ``DisplacementLocal``, the SE(3) logarithm's translation, both in its
   joint axes, expressed here in the model's bushing axes) against what hardpoints'
   ``bushing_deflections`` measures on the same poses, per law.
3. **hardpoints' force balance at Exudyn's poses** (the rod spin on a universal joint in both, so
   that every joint is the same): the largest net force and moment on a moving body, the joint
   reactions chosen by least squares, and how far one Newton step of hardpoints' solver would move
   the marks from there. Where every element's law agrees with Exudyn's, all three vanish.

``docs/validation.md`` ("The elastokinematic fit on Exudyn's marks") quotes the first table.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence

import numpy as np
from exudyn_corner import (
    ROD_SPIN_STIFFNESS,
    Poses,
    _frame_with_x,
    paper_load_cases,
    simulate_corner,
    solved_poses,
)

from hardpoints import sim
from hardpoints.io.model import model_from_document, read_model
from hardpoints.sim import Model
from hardpoints.sim._solver import (
    Assembly,
    _residual,
    _stiffness,
    assemble,
    bushing_deflections,
    bushing_wrenches,
    equilibrated_kkt,
)

#: The moving parts that carry marks, in the order of the columns.
PARTS = ("front_arm", "rear_arm", "spindle", "steering_rod")
#: The bushings of the model file, which Exudyn builds as ``RigidBodySpringDamper`` connectors.
BUSHINGS = ("bushing_B", "bushing_A", "top_mount")
#: Tyre forces (N) and rack travels (mm) of the paper's 9 load cases, for ``sim.simulate``.
FZ, RACK = (1000.0, 4000.0, 7000.0), (-40.0, 0.0, 40.0)


# ------------------------------------------------------------------------------ the models
def mcpherson(laws: dict[str, str] | None = None, *, exudyns_rod: bool = False) -> Model:
    """The built-in ``mcpherson``, changed in its document and read again.

    Parameters
    ----------
    laws : dict of str to str, optional
        ``[[bushings]] law`` of the named bushings (the others keep the default).
    exudyns_rod : bool
        Model the steering rod as the Exudyn build's ``rod_spin="spring"`` does: the universal
        joint ``tie_rod_inner`` made spherical, the rod's spin held by an intrinsic bushing between
        rack and rod with only a torsional stiffness, about the rod axis.
    """
    document = copy.deepcopy(read_model("mcpherson").document)
    for table in document["bushings"]:
        table["law"] = (laws or {}).get(table["name"], table.get("law", "rotation_vector"))
    if exudyns_rod:
        inner = next(t for t in document["joints"] if t["name"] == "tie_rod_inner")
        inner["type"] = "spherical"
        del inner["axis"], inner["axis2"]
        document["bushings"].append(
            {
                "name": "rod_spin",
                "bodies": inner["bodies"],
                "at": inner["at"],
                "axis": ["tie_rod_inner", "tie_rod_outer"],
                "axial": 0.0,
                "radial": 0.0,
                "torsional": ROD_SPIN_STIFFNESS,
                "conical": 0.0,
                "law": "intrinsic",
            }
        )
    return model_from_document(document, source="mcpherson (validation/model_form.py)")


def all_intrinsic() -> dict[str, str]:
    """Every bushing of the model file on the intrinsic law."""
    return dict.fromkeys(BUSHINGS, "intrinsic")


# ------------------------------------------------------------------------------ 1. the floor
def floor(model: Model, *, rod_spin: str = "spring") -> dict[str, float]:
    """Per moving part, the largest distance (mm) between a mark as ``model`` solved by hardpoints'
    simulator and as Exudyn puts it, in the paper's 9 load cases."""
    corner = simulate_corner(paper_load_cases(), rod_spin=rod_spin)
    ours = sim.simulate(model, fz=list(FZ), rack=list(RACK)).measurement
    rows = [ours.load_cases.index(label) for label in corner.labels]
    out = {}
    for part in PARTS:
        p, q = corner.parts.index(part), ours.parts.index(part)
        gap = np.linalg.norm(ours.points[rows, q, : len(corner.marks[p])] - corner.points[:, p], axis=-1)
        out[part] = float(gap.max())
    return out


def _floor_rows() -> list[tuple[str, str, Model, str]]:
    """Table 1's rows: hardpoints' side, Exudyn's side, the model, Exudyn's rod spin."""
    return [
        ("rotation_vector (as built)", "rod spin on a spring", mcpherson(), "spring"),
        ("intrinsic bushing_B", "rod spin on a spring", mcpherson({"bushing_B": "intrinsic"}), "spring"),
        ("intrinsic bushing_A", "rod spin on a spring", mcpherson({"bushing_A": "intrinsic"}), "spring"),
        ("intrinsic top_mount", "rod spin on a spring", mcpherson({"top_mount": "intrinsic"}), "spring"),
        ("intrinsic, all three", "rod spin on a spring", mcpherson(all_intrinsic()), "spring"),
        (
            "intrinsic, rod spin on a spring",
            "rod spin on a spring",
            mcpherson(all_intrinsic(), exudyns_rod=True),
            "spring",
        ),
        ("rotation_vector", "rod on a universal joint", mcpherson(), "universal"),
        ("intrinsic, all three", "rod on a universal joint", mcpherson(all_intrinsic()), "universal"),
    ]


def floor_table() -> str:
    """Table 1, as printed."""
    head = f"{'hardpoints':<33} {'Exudyn':<26}" + "".join(f"{p:>13}" for p in PARTS)
    lines = [
        "model-form floor: largest distance (mm) of a part's mark between hardpoints.sim and Exudyn, "
        "same parameters, paper's 9 load cases",
        head,
    ]
    for ours, theirs, model, rod in _floor_rows():
        values = floor(model, rod_spin=rod)
        lines.append(f"{ours:<33} {theirs:<26}" + "".join(f"{values[p]:>13.3g}" for p in PARTS))
    return "\n".join(lines)


# ------------------------------------------------------------------------------ Exudyn's poses
def _state(
    model: Model, rod_spin: str = "universal"
) -> tuple[Assembly, np.ndarray, np.ndarray, np.ndarray, Poses]:
    """hardpoints' assembly of ``model`` and Exudyn's poses in its body order: (asm, R, c, inputs, poses)."""
    cases = paper_load_cases()
    poses = solved_poses(cases, rod_spin=rod_spin)
    asm = assemble(model)
    order = [poses.bodies.index(body) for body in asm.bodies]
    R, t = poses.R[:, order], poses.t[:, order]
    c = np.einsum("lnij,nj->lni", R, asm.origin) + t
    inputs = np.array([[fz, rack] for fz, rack in cases])  # the model's inputs: fz, rack
    return asm, R, c, inputs, poses


def _exudyn_axes(poses_bushing: np.ndarray, model: Model, name: str) -> np.ndarray:
    """Exudyn's ``(DisplacementLocal, Rotation)`` of bushing ``name`` (L, 6), in the model's axes.

    Exudyn's joint axes share the axial direction with the model's bushing axes but choose their
    own radial ones, a fixed turn ``Q`` about the axial axis; its deflection reads ``Q v`` in the
    model's axes (the mid-frames of the two differ by the same ``Q``).
    """
    bushing = next(b for b in model.bushings if b.name == name)
    Q = bushing.R_design_bushing.T @ _frame_with_x(bushing.R_design_bushing[:, 0])
    return np.concatenate([poses_bushing[:, :3] @ Q.T, poses_bushing[:, 3:] @ Q.T], axis=1)


def deflection_table() -> str:
    """Table 2, as printed."""
    lines = [
        "bushing deflections at Exudyn's poses (9 load cases), largest difference from Exudyn's connector "
        "outputs, in the bushing axes",
        f"{'bushing':<10} {'turn deg':>9} {'rotation rad':>13} {'translation mm':>15} law",
    ]
    for law in ("rotation_vector", "intrinsic"):
        model = mcpherson(dict.fromkeys(BUSHINGS, law))
        asm, R, c, _, poses = _state(model)
        u, phi, _ = bushing_deflections(asm, R, c)
        for k, bushing in enumerate(model.bushings):
            theirs = _exudyn_axes(poses.deflections[bushing.name], model, bushing.name)
            turn = np.degrees(np.linalg.norm(phi[:, k], axis=-1)).max()
            lines.append(
                f"{bushing.name:<10} {turn:>9.1f} {np.abs(phi[:, k] - theirs[:, 3:]).max():>13.2g} "
                f"{np.abs(u[:, k] - theirs[:, :3]).max():>15.2g} {law}"
            )
    return "\n".join(lines)


def _exudyns_points(asm: Assembly, R: np.ndarray, c: np.ndarray) -> np.ndarray:
    """(L, N-1, 6): the wrenches that move each intrinsic bushing's force from the mid-point to
    where Exudyn's connector applies it: ``x_b - R_m rho / 2`` on the inner sleeve's body,
    ``x_a + R_m rho / 2`` on the outer one's (``rho`` the SE(3) logarithm's translation), which
    differ from the mid-point by ``(x_b - x_a - R_m rho) / 2``, second order in the turn."""
    rho, _, R_m = bushing_deflections(asm, R, c)
    force_b, _, at = bushing_wrenches(asm, R, c)
    a, b = asm.bushing_bodies.T
    x_a = np.einsum("lkij,kj->lki", R[:, a], asm.bushing_local[:, 0]) + c[:, a]
    x_b = np.einsum("lkij,kj->lki", R[:, b], asm.bushing_local[:, 1]) + c[:, b]
    half = 0.5 * np.einsum("lkij,lkj->lki", R_m, rho)
    on_b = np.cross(x_b - half - at, force_b) * asm.bushing_intrinsic[None, :, None]
    on_a = np.cross(x_a + half - at, -force_b) * asm.bushing_intrinsic[None, :, None]
    out = np.zeros((len(R), asm.n_bodies, 6))
    np.add.at(out, (slice(None), b, slice(3, 6)), on_b)
    np.add.at(out, (slice(None), a, slice(3, 6)), on_a)
    return out[:, 1:]


def balance(model: Model, *, exudyns_points: bool = False) -> tuple[float, float, float]:
    """hardpoints' equations of ``model`` at Exudyn's poses (rod spin on a universal joint).

    With ``exudyns_points`` each intrinsic bushing's force acts where Exudyn's connector applies
    it (:func:`_exudyns_points`) instead of at the mid-point.

    Returns
    -------
    force : float, N
        The largest net force on a moving body, the joint reactions chosen by least squares
        (forces and moments over the body size weighed alike).
    moment : float, N*mm
        The largest net moment on a moving body about its reference point, likewise.
    step : float, mm
        The largest move of a mark that one Newton step of hardpoints' solver makes from there.
    """
    asm, R, c, inputs, _ = _state(model)
    batch, m = len(R), asm.n_rows
    wrench, g, J = _residual(asm, R, c, np.zeros((batch, m)), inputs)
    if exudyns_points:
        wrench = wrench + _exudyns_points(asm, R, c)
    n = wrench.shape[1] * 6
    weight = np.concatenate([np.ones((len(asm.size) - 1, 3)), np.repeat(1 / asm.size[1:, None], 3, 1)], 1)
    JT = np.swapaxes(J.reshape(batch, m, n), 1, 2) * weight.reshape(1, n, 1)
    lam = np.array(
        [np.linalg.lstsq(JT[i], -(wrench[i] * weight).reshape(n), rcond=None)[0] for i in range(batch)]
    )
    net = wrench + np.einsum("lmnk,lm->lnk", J, lam)
    kkt, row, col = equilibrated_kkt(_stiffness(asm, R, c, lam, inputs), J.reshape(batch, m, n))
    rhs = -np.concatenate([net.reshape(batch, n), g], axis=1)
    dq = (np.linalg.solve(kkt, (rhs * row)[..., None])[..., 0] * col)[:, :n].reshape(batch, -1, 6)
    step = 0.0
    for body in model.bodies:
        if body.measured and body.name != model.ground:
            i = asm.bodies.index(body.name)
            x = np.einsum("lij,mj->lmi", R[:, i], body.marks - asm.origin[i]) + c[:, i, None]
            move = dq[:, i - 1, None, :3] + np.cross(dq[:, i - 1, None, 3:], x - c[:, i, None])
            step = max(step, float(np.linalg.norm(move, axis=-1).max()))
    return float(np.abs(net[..., :3]).max()), float(np.abs(net[..., 3:]).max()), step


def balance_table() -> str:
    """Table 3, as printed."""
    rows: Sequence[tuple[str, dict[str, str], bool]] = [
        ("rotation_vector", {}, False),
        ("intrinsic bushing_B", {"bushing_B": "intrinsic"}, False),
        ("intrinsic bushing_A", {"bushing_A": "intrinsic"}, False),
        ("intrinsic top_mount", {"top_mount": "intrinsic"}, False),
        ("intrinsic, all three", all_intrinsic(), False),
        ("intrinsic, Exudyn's points", all_intrinsic(), True),
    ]
    lines = [
        "hardpoints' equations at Exudyn's poses (rod on a universal joint in both), 9 load cases",
        f"{'hardpoints':<26} {'net force N':>12} {'net moment N*mm':>16} {'Newton step mm':>15}",
    ]
    for label, laws, points in rows:
        force, moment, step = balance(mcpherson(laws), exudyns_points=points)
        lines.append(f"{label:<26} {force:>12.3g} {moment:>16.3g} {step:>15.3g}")
    return "\n".join(lines)


def main() -> None:
    print(floor_table())
    print()
    print(deflection_table())
    print()
    print(balance_table())


if __name__ == "__main__":
    main()
