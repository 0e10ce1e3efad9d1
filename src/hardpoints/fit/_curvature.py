"""The fit's curvature: the second-order covariance of the estimate along its longest directions.

The Gauss-Newton covariance ``C = noise^2 (J^T J)^-1`` is the covariance of the estimate to first
order in the noise. Where the model is curved on the scale of the estimate's own spread it is not
enough. Write the unknowns ``z`` (the kept scaled parameters, the marks, the scene), the predicted
marks ``f(z)``, and the estimate ``z_hat = z + d1 + d2 + ...`` in powers of the noise ``eps``.
Expanding the normal equations to second order (``F[u, v]`` the second derivative of ``f``,
``L = (J^T J)^-1 J^T``)::

    d1 = L eps,        d2 = -1/2 L F[d1, d1]   (+ a term of the residual, small when the
                                                likelihood ratio follows its chi-square)

``d1`` is Gaussian with covariance ``C``; write it ``d1 = sum_k xi_k s_k`` (``xi_k`` independent
N(0, 1), ``s_k`` the 1-sigma steps along the principal directions of the parameters' block, the
marks and the scene carried along by their regression on it). Then ``d2 = sum_jk xi_j xi_k B_jk``
with ``B_jk = -1/2 L F[s_j, s_k]``, uncorrelated with ``d1``, of covariance::

    Cov(d2) = 2 sum_k B_kk B_kk^T + 4 sum_{j<k} B_jk B_jk^T

This is the share of the **parameter-effects curvature** (Bates and Watts 1980): a valley of the
cost that bends. On the mcpherson the series of the coil spring and the top mount's axial
stiffness, with the spindle's height, is pinned to a small fraction of either one's sigma, and the
valley bends by several times that across the spread of the two: the first-order ellipsoid is a
thin flat slab about a curved banana, and the truth falls outside it while every marginal
interval and the likelihood-ratio region hold (``docs/fit.md``, "The second-order term").

``F[s, s]`` is a one-sided difference along ``h s`` (``h`` = :data:`STEP`: the third-order error
is ``h`` times smaller than from ``s`` itself), ``F[s_j, s_k]`` from ``F[s_j + s_k]``; the
directions are the :data:`DIRECTIONS` longest (in scaled units, mm or percent) of those the data
determine (1-sigma at most :data:`~._identifiability.MAX_SIGMA` scaled units; along a weaker one
the expansion means nothing and its parameters are not determined anyway), the cross terms among
those whose own offset ``B_kk`` is at least :data:`SHARE` of a sigma (the Mahalanobis norm in
``C``). One solve of the model per term: ``DIRECTIONS`` + up to ``DIRECTIONS (DIRECTIONS - 1) / 2``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._identifiability import MAX_SIGMA
from ._solve import Problem, Solution, update_scene

__all__ = ["DIRECTIONS", "SHARE", "STEP", "Curvature", "curvature"]

#: The longest directions examined.
DIRECTIONS = 4
#: A direction whose second-order offset is below this many sigmas (Mahalanobis, in the first-order
#: covariance of the parameters) is left out of the cross terms.
SHARE = 0.1
#: The difference step along a 1-sigma direction (a fraction of it).
STEP = 0.25
#: Where the model has no equilibrium at a step, it is divided by 4, at most this many times (then
#: the direction is left out).
RETRIES = 3


@dataclass(frozen=True, eq=False)
class Curvature:
    """The second-order term of the estimate, ``d2 = sum_jk xi_j xi_k offsets[j, k]``.

    Attributes
    ----------
    steps : ndarray, shape (m, n_z)
        The 1-sigma steps ``s_k`` of the unknowns ``z`` (kept scaled parameters, then the nuisance
        basis' coordinates).
    offsets : ndarray, shape (m, m, n_z)
        ``B_jk``, symmetric in ``j, k``; zero for the cross terms left out.
    """

    steps: np.ndarray
    offsets: np.ndarray

    def covariance(
        self,
        derivative: np.ndarray | None = None,
        slope: np.ndarray | None = None,
        bend: np.ndarray | None = None,
    ) -> np.ndarray:
        """``Cov(d2)`` of the unknowns, or of quantities ``q_i = g_i((derivative @ z)_i)``.

        Parameters
        ----------
        derivative : ndarray, shape (k, n_z), optional
            A linear map of the unknowns (default: the identity).
        slope, bend : ndarray, shape (k,), optional
            ``g_i'`` and ``g_i''`` at the optimum (default 1 and 0): ``q``'s own curvature (a
            stiffness from its logarithm) is then in its second-order term.

        Returns
        -------
        ndarray, shape (k, k)
        """
        D = np.eye(self.offsets.shape[-1]) if derivative is None else derivative
        g1 = np.ones(D.shape[0]) if slope is None else slope
        g2 = np.zeros(D.shape[0]) if bend is None else bend
        moved = self.steps @ D.T  # (m, k)
        out = np.zeros((D.shape[0], D.shape[0]))
        m = len(self.steps)
        for j in range(m):
            for k in range(j, m):
                b = g1 * (D @ self.offsets[j, k]) + 0.5 * g2 * moved[j] * moved[k]
                out += (2.0 if j == k else 4.0) * np.outer(b, b)
        return out


def curvature(
    problem: Problem,
    solution: Solution,
    keep: np.ndarray,
    J: np.ndarray,
    covariance: np.ndarray,
    noise_mm: float,
) -> Curvature:
    """The second-order term of the estimate along its longest determined directions (the module).

    Parameters
    ----------
    problem : Problem
    solution : Solution
        The optimum.
    keep : ndarray, shape (P, n_kept)
        The directions of the scaled parameters the data see.
    J : ndarray, shape (3n, n_z)
        Derivative of the residuals with respect to ``z``: the kept scaled parameters
        (``J_params * scales @ keep``), then the nuisance (``J_nuisance``).
    covariance : ndarray, shape (n_z, n_z)
        The first-order covariance of ``z``, ``noise^2 (J^T J)^+``.
    noise_mm : float

    Returns
    -------
    Curvature
    """
    n_kept = keep.shape[1]
    n_z = covariance.shape[0]
    block = covariance[:n_kept, :n_kept]
    values, vectors = np.linalg.eigh(block)
    order = [k for k in np.argsort(-values) if 0 < values[k] <= MAX_SIGMA**2][:DIRECTIONS]
    e0 = solution.residuals.reshape(-1)
    # B = -1/2 L F with L = (J^T J)^-1 (-J)^T, the derivative of the prediction being -J
    gain = covariance @ J.T / (2.0 * noise_mm**2)

    def second(step: np.ndarray) -> np.ndarray | None:
        """``F[step, step]`` (3n,), mm; None where the model has no equilibrium near ``step``."""
        h = STEP
        for _ in range(RETRIES + 1):
            e = _residuals_at(problem, solution, keep, h * step)
            if e is not None:
                return 2.0 * ((e0 - e) + J @ (h * step)) / h**2
            h /= 4.0
        return None

    steps, diagonal = [], []
    for k in order:
        step = covariance[:, :n_kept] @ vectors[:, k] / np.sqrt(values[k])
        F = second(step)
        if F is not None:
            steps.append(step)
            diagonal.append(F)
    m = len(steps)
    offsets = np.zeros((m, m, n_z))
    inverse = np.linalg.pinv(block, hermitian=True)
    significant = []
    for k in range(m):
        offsets[k, k] = gain @ diagonal[k]
        b = offsets[k, k, :n_kept]
        if float(b @ inverse @ b) >= SHARE**2:
            significant.append(k)
    for a, j in enumerate(significant):
        for k in significant[a + 1 :]:
            F = second(steps[j] + steps[k])
            if F is None:
                continue
            offsets[j, k] = offsets[k, j] = gain @ (0.5 * (F - diagonal[j] - diagonal[k]))
    return Curvature(np.array(steps).reshape(m, n_z), offsets)


def _residuals_at(
    problem: Problem, solution: Solution, keep: np.ndarray, dz: np.ndarray
) -> np.ndarray | None:
    """The residuals (3n,) with the unknowns moved by ``dz`` (n_z,) from the optimum; None where the
    model has no equilibrium."""
    n_kept = keep.shape[1]
    u = solution.u + problem.scales * (keep @ dz[:n_kept])
    state = problem.state(u, start=solution.state)
    if state is None:
        return None
    dmarks, scene = problem.nuisance_step(dz[n_kept:])
    A, b = update_scene(solution.A, solution.b, scene[:, :3], scene[:, 3:], problem.observations.centroid)
    return problem.residuals(state, solution.marks + dmarks, A, b).reshape(-1)
