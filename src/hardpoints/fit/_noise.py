"""The noise of the rigid-body fits alone, and the test of the model against it.

The fit's observation model is nested in a model that knows nothing of the suspension: every
measured part has its own shape (its marks' coordinates) and its own free pose in every load case.
That rigid-body model (a generalised Procrustes fit per part) leaves the residual ``SSR_rigid``
with ``dof_rigid = 3 n - (3 K + 6 P L - 6 P)`` degrees of freedom (n marks measured, K marks, P
parts, L load cases; 6 per part for the free choice of its frame): ``SSR_rigid / dof_rigid`` is the
mark noise, whatever the model. If the model explains the data, the extra residual it leaves,
``SSR_model - SSR_rigid``, is noise too, with ``dof_model - dof_rigid`` degrees of freedom, and

    F = [(SSR_model - SSR_rigid) / (dof_model - dof_rigid)] / [SSR_rigid / dof_rigid]

follows Fisher's F distribution: the chi-square test of the model's residuals against the pose
fits' noise, with the noise itself estimated. A small p-value says the model does not explain the
data (non-linear rubber, a missing element, a wrong load).
"""

from __future__ import annotations

import numpy as np

from .._stats import fdtrc
from ..kinematics import fit_poses
from ..measurement import Measurement

__all__ = ["RigidFit", "rigid_fit", "model_test"]

#: Generalised Procrustes iterations at most, and the relative change of SSR that ends them.
MAX_ITERATIONS = 100
TOLERANCE = 1e-12


class RigidFit:
    """The rigid-body fit of every part: its residual and degrees of freedom.

    Attributes
    ----------
    ssr : float
        Sum of squared coordinate residuals, mm^2.
    dof : int
    noise_mm : float
        ``sqrt(ssr / dof)``.
    """

    def __init__(self, ssr: float, dof: int) -> None:
        self.ssr = float(ssr)
        self.dof = int(dof)
        self.noise_mm = float(np.sqrt(ssr / dof)) if dof > 0 else float("nan")


def rigid_fit(measurement: Measurement) -> RigidFit:
    """Fit every part's shape and its pose in every load case (generalised Procrustes), batched.

    Parameters
    ----------
    measurement : Measurement
        ``points`` (L, P, M, 3) mm; NaN marks are left out.

    Returns
    -------
    RigidFit
    """
    y = measurement.points  # (L, P, M, 3)
    seen = np.isfinite(y).all(axis=-1)  # (L, P, M)
    counts = seen.sum(axis=0)  # (P, M)
    shape = np.where(seen[..., None], y, 0.0).sum(axis=0) / np.maximum(counts, 1)[..., None]
    shape = np.where((counts > 0)[..., None], shape, np.nan)
    previous = np.inf
    ssr = np.inf
    for _ in range(MAX_ITERATIONS):
        poses = fit_poses(np.broadcast_to(shape, y.shape), y)
        R = np.where(poses.fitted[..., None, None], poses.R_world_part, np.eye(3))
        t = np.where(poses.fitted[..., None], poses.t_world_part, 0.0)
        back = np.einsum("lpji,lpmj->lpmi", R, y - t[:, :, None])  # measured marks in the part's frame
        shape = np.where(seen[..., None], back, 0.0).sum(axis=0) / np.maximum(counts, 1)[..., None]
        shape = np.where((counts > 0)[..., None], shape, np.nan)
        fitted = np.einsum("lpij,pmj->lpmi", R, np.nan_to_num(shape)) + t[:, :, None]
        ssr = float(np.where(seen[..., None], (y - fitted) ** 2, 0.0).sum())
        if previous - ssr <= TOLERANCE * ssr:
            break
        previous = ssr
    marks = int((counts > 0).sum())
    parts = int((counts > 0).any(axis=1).sum())
    dof = 3 * int(seen.sum()) - (3 * marks + 6 * int(poses.fitted.sum()) - 6 * parts)
    return RigidFit(ssr, dof)


def model_test(ssr_model: float, dof_model: int, rigid: RigidFit, floor_mm: float) -> tuple[float, float]:
    """The F statistic of the model's extra residual against the rigid fits' noise, and its p-value.

    Parameters
    ----------
    ssr_model : float, mm^2
    dof_model : int
    rigid : RigidFit
    floor_mm : float
        The noise below which the data are taken as exact.

    Returns
    -------
    statistic : float
    p_value : float
        Probability of an F at least this large if the model explained the data.
    """
    extra_dof = dof_model - rigid.dof
    if extra_dof <= 0 or rigid.dof <= 0:
        return float("nan"), float("nan")
    noise2 = max(rigid.ssr / rigid.dof, floor_mm**2)
    statistic = max(ssr_model - rigid.ssr, 0.0) / extra_dof / noise2
    return float(statistic), fdtrc(extra_dof, rigid.dof, statistic)
