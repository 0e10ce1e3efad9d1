"""Results built by hand, without the pipeline: for the tests of the result file and of the report.

``tests/support`` is on pytest's ``pythonpath`` (``pyproject.toml``)::

    import result_examples as examples

- :func:`identified`: the example corner (``hardpoints.testing.pseudo_mcpherson``, as in
  ``examples/pseudo_mcpherson``) as an identification would report it: poses fitted to the
  measured marks by Kabsch (here, not hardpoints'), every joint at its true location, its
  trajectory where S1 sees that point carried by S2, a plausible first-order uncertainty.
- :func:`every_oddity`: one result with every kind of value a file must carry: each joint type,
  no location, NaN in every array, an infinite and a NaN covariance, per-load-case extras, nested
  extras, hostile and non-ASCII names, outliers, warnings, Monte Carlo.
- :func:`long_sweep`: L load cases of random numbers, fast, for the sidecar.
- :func:`assert_same_result`: every field equal, NaN where NaN.
"""

from __future__ import annotations

import math

import numpy as np

from hardpoints.result import CHI2_95, JointResult, JointUncertainty, PartFit, Result
from hardpoints.testing import pseudo_mcpherson

SLIDING = {"spherical_translational", "strut", "cylindrical"}
#: First-order 1-sigma (mm) of the location along its principal directions, by joint.
SIGMAS = {
    "ball_front": (0.145, 0.045, 0.040),
    "ball_rear": (0.150, 0.050, 0.041),
    "tie_rod_outer": (0.130, 0.060, 0.050),
    "tie_rod_inner": (0.708, 0.120, 0.050),
    "bushing_front": (0.210, 0.090, 0.080),
    "bushing_rear": (0.190, 0.085, 0.070),
    "strut": (3.230, 0.300, 0.150),
}
#: Bounds on the model error of the elastic joints: location (mm), axis (degrees).
SYSTEMATIC = {"bushing_front": (4.2, None), "bushing_rear": (2.1, None), "strut": (6.5, 0.41)}
STRUT_NOTE = (
    "strut top mount is elastic: the point found is where the chassis best stays on the strut axis, "
    "which the mount's deflection shifts"
)


def example_scene():
    """The scene of ``examples/pseudo_mcpherson`` (``examples/make_examples.py``)."""
    return pseudo_mcpherson(np.random.default_rng(2027), noise_mm=0.02, body_motion=True)


def kabsch(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """R, t with b ~ R a + t, for (..., M, 3) point sets (a reflection guard, no weights)."""
    ca, cb = a.mean(axis=-2, keepdims=True), b.mean(axis=-2, keepdims=True)
    U, _, Vt = np.linalg.svd(np.swapaxes(a - ca, -1, -2) @ (b - cb))
    d = np.sign(np.linalg.det(np.swapaxes(Vt, -1, -2) @ np.swapaxes(U, -1, -2)))
    D = np.zeros(U.shape)
    D[..., 0, 0] = D[..., 1, 1] = 1.0
    D[..., 2, 2] = d
    R = np.swapaxes(Vt, -1, -2) @ D @ np.swapaxes(U, -1, -2)
    return R, cb[..., 0, :] - np.einsum("...ij,...j->...i", R, ca[..., 0, :])


def covariance(sigma, seed: int) -> np.ndarray:
    """An SPD covariance (mm^2) with these principal 1-sigma, along random directions."""
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    return q @ np.diag(np.square(sigma)) @ q.T


def identified(scene=None, *, uncertainty: str = "first_order", monte_carlo: bool = False) -> Result:
    """The example corner as identified (see the module docstring)."""
    scene = example_scene() if scene is None else scene
    m = scene.measurement
    n, ref = len(m.load_cases), m.reference_index
    noise = 0.0191
    poses, parts = {}, []
    for part in scene.mechanism.parts:  # in the mechanism's order, as the pipeline reports them
        p = m.part_index(part)
        count = len(m.marks[p])
        marks = m.points[:, p, :count]
        R, t = kabsch(np.repeat(marks[ref][None], n, axis=0), marks)
        fitted = np.einsum("lij,mj->lmi", R, marks[ref]) + t[:, None]
        residuals = np.linalg.norm(fitted - marks, axis=-1)
        residuals[ref] = np.nan
        finite = residuals[np.isfinite(residuals)]
        poses[part] = (R, t)
        parts.append(
            PartFit(
                name=part,
                marks=tuple(m.marks[p]),
                n_load_cases=n,
                rms_fit_residual_mm=float(np.sqrt(np.mean(finite**2))),
                max_fit_residual_mm=float(finite.max()),
                mark_residuals_mm=residuals,
                reference_marks_mm=marks[ref].copy(),
            )
        )
    joints = []
    for k, spec in enumerate(scene.mechanism.joints):
        true = scene.truth[spec.name]
        location = np.asarray(true["location"], dtype=float)
        axis = None if true["axis"] is None else np.asarray(true["axis"], dtype=float)
        (R1, t1), (R2, t2) = poses[spec.parts[0]], poses[spec.parts[1]]
        trajectory = np.einsum("lji,lj->li", R1, np.einsum("lij,j->li", R2, location) + t2 - t1)
        offsets = trajectory - location
        extra: dict = {}
        if spec.type in SLIDING and axis is not None:
            travel = offsets @ axis
            residuals = np.linalg.norm(offsets - np.outer(travel, axis), axis=1)
            extra = {"solver": "default", "iterations": 7, "travel_mm": travel}
        else:
            residuals = np.linalg.norm(offsets, axis=1)
            if spec.type == "elastic":
                extra = {"deflection_rms_mm": float(np.sqrt(np.mean(residuals**2))), "deflection_max_mm": 0.0}
        residuals[ref] = np.nan
        cov = covariance(SIGMAS[spec.name], seed=k)
        angle = None if axis is None else 0.02 + 0.03 * k
        first = JointUncertainty(
            method="first_order",
            noise_mm=noise,
            covariance_mm2=cov,
            axis_sigma_deg=angle,
            axis_cone_95_deg=None if angle is None else angle * math.sqrt(CHI2_95[2]),
        )
        sampled = JointUncertainty(
            method="monte_carlo",
            noise_mm=noise,
            covariance_mm2=1.1 * cov,
            axis_sigma_deg=None if angle is None else 1.05 * angle,
            axis_cone_95_deg=None if angle is None else 1.05 * angle * math.sqrt(CHI2_95[2]),
            draws=200,
        )
        finite = residuals[np.isfinite(residuals)]
        joints.append(
            JointResult(
                name=spec.name,
                type=spec.type,
                parts=tuple(spec.parts),
                location=location,
                axis=axis,
                rms_residual_mm=float(np.sqrt(np.mean(finite**2))),
                max_residual_mm=float(finite.max()),
                singular_values=np.array([0.855, 0.830, 0.207]),
                notes=[STRUT_NOTE] if spec.name == "strut" else [],
                residuals_mm=residuals,
                trajectory_mm=trajectory,
                extra=extra,
                uncertainty=first if uncertainty == "first_order" else None,
                monte_carlo=sampled if monte_carlo else None,
                systematic_mm=SYSTEMATIC.get(spec.name, (None, None))[0],
                axis_systematic_deg=SYSTEMATIC.get(spec.name, (None, None))[1],
            )
        )
    return Result(
        mechanism=scene.mechanism.name,
        source="examples/pseudo_mcpherson/marks.csv",
        reference_load_case=m.reference,
        load_cases=tuple(m.load_cases),
        noise_mm=noise,
        noise_source="estimated from the pose-fit residuals (240 degrees of freedom)",
        parts=parts,
        joints=joints,
        warnings=["joint 'strut': the joint centre is weakly determined along [-0.058, -0.299, 0.952]"],
        outliers=[],
        uncertainty_method=uncertainty,
    )


#: Names a file must carry as written: markup, quotes, escapes, non-ASCII, a lone surrogate,
#: control characters, a very long one.
ODD_NAMES = (
    '<b onmouseover="x">arm</b>',
    "a \\ b \"c\" 'd'",
    "\u524d\u4e0b\u63a7\u5236\u81c2 \U0001f697 \u05e9\u05dc\u05d5\u05dd e\u0301",
    "lone \ud800 surrogate, \x00\t\n\x1b controls",
    "L" * 300,
)


def every_oddity() -> Result:
    """One result with every kind of value (see the module docstring); 4 load cases."""
    n = 4
    cases = ("0", ODD_NAMES[1], "fz1000_rack-40", ODD_NAMES[2])
    nan3 = np.full(3, np.nan)
    trajectory = np.array([[1.0, 2.0, 3.0], [np.nan] * 3, [1.5, np.nan, 3.5], [1e300, -1e-300, 0.0]])
    axis = np.array([0.0, 0.6, 0.8])
    parts = [
        PartFit(
            name=ODD_NAMES[0],
            marks=("1", ODD_NAMES[3], "3"),
            n_load_cases=3,
            rms_fit_residual_mm=0.031,
            max_fit_residual_mm=float("nan"),
            mark_residuals_mm=np.array(
                [[np.nan] * 3, [0.01, np.inf, 0.02], [0.03, np.nan, 0.0], [1e-310, 5e-324, 1e308]]
            ),
            reference_marks_mm=np.array([[0.0, 0.0, 0.0], [np.nan, np.nan, np.nan], [10.0, np.nan, -1e6]]),
        ),
        PartFit(
            name="empty",
            marks=(),
            n_load_cases=0,
            rms_fit_residual_mm=float("nan"),
            max_fit_residual_mm=float("nan"),
            mark_residuals_mm=np.zeros((n, 0)),
            reference_marks_mm=np.zeros((0, 3)),
        ),
    ]
    joints = [
        JointResult(
            name=ODD_NAMES[4],
            type="universal",
            parts=(ODD_NAMES[0], "empty"),
            location=np.array([1.0, 2.0, 3.0]),
            axis=axis,
            axis2=np.array([1.0, 0.0, 0.0]),
            rms_residual_mm=0.1,
            max_residual_mm=0.2,
            singular_values=np.array([1.0, np.nan, 1e-17]),
            well_determined=False,
            notes=["a note", ODD_NAMES[3]],
            residuals_mm=np.array([np.nan, 0.1, np.inf, -0.0]),
            trajectory_mm=trajectory,
            extra={
                "axis_residual_deg": 0.01,
                "axes_singular_values": [1.0, 0.5],
                "travel_mm": np.array([0.0, 1.0, np.nan, -2.5]),
                'odd key \u00e9/."': np.array([1.0, 2.0, 3.0, 4.0]),
                "nested": {"a": [1, 2.5, None, {"b": "c"}], "flag": True, "nan": float("nan")},
                "count": np.int64(3),
                "matrix": np.eye(2),
            },
            uncertainty=JointUncertainty(
                "first_order",
                0.02,
                np.array([[np.inf, 0.0, 0.0], [0.0, 0.01, np.nan], [0.0, np.nan, 0.01]]),
                axis_sigma_deg=float("nan"),
                axis_cone_95_deg=float("inf"),
                axis2_sigma_deg=0.5,
                axis2_cone_95_deg=1.2,
            ),
            monte_carlo=JointUncertainty(
                "monte_carlo",
                0.02,
                covariance(SIGMAS["strut"], 9),
                axis_sigma_deg=0.1,
                axis_cone_95_deg=0.25,
                axis2_sigma_deg=0.2,
                axis2_cone_95_deg=0.5,
                draws=1000,
            ),
        ),
        JointResult(
            name="slider",
            type="prismatic",
            parts=("empty", ODD_NAMES[0]),
            location=None,
            axis=axis,
            residuals_mm=np.full(n, np.nan),
            trajectory_mm=np.full((n, 3), np.nan),
            extra={"slide_mm": np.array([0.0, 1.0, 2.0, 3.0])},
            uncertainty=JointUncertainty(
                "first_order", float("nan"), None, axis_sigma_deg=0.3, axis_cone_95_deg=0.7
            ),
        ),
        JointResult(
            name="ball",
            type="spherical",
            parts=("a", "b"),
            location=np.array([np.nan, 1.0, 2.0]),
            residuals_mm=np.array([np.nan, 0.0, 1.0, 2.0]),
            trajectory_mm=np.vstack([nan3, [1.0, 1.0, 2.0], [1.0, 1.0, 2.0], nan3]),
            uncertainty=JointUncertainty("first_order", 0.02, np.full((3, 3), np.nan)),
        ),
        JointResult(
            name="hinge",
            type="revolute",
            parts=("a", "b"),
            location=np.zeros(3),
            axis=np.array([0.0, 0.0, 1.0]),
            residuals_mm=np.zeros(n),
            trajectory_mm=np.zeros((n, 3)),
            uncertainty=None,
        ),
    ]
    return Result(
        mechanism=ODD_NAMES[2],
        source=ODD_NAMES[1],
        reference_load_case="0",
        load_cases=cases,
        noise_mm=float("nan"),
        noise_source="given by the user",
        parts=parts,
        joints=joints,
        warnings=[ODD_NAMES[3], "plain"],
        outliers=[
            {"part": ODD_NAMES[0], "mark": "3", "load_case": cases[1], "offset_mm": 1.44},
            {"part": "empty", "mark": "x", "load_case": "0", "offset_mm": float("nan")},
        ],
        outlier_runs=[
            {
                "part": ODD_NAMES[0],
                "mark": "3",
                "first_load_case": cases[1],
                "last_load_case": cases[1],
                "load_cases": 1,
                "max_offset_mm": 1.44,
                "swapped_with": (ODD_NAMES[1], "m\u00e9"),
            },
            {
                "part": "empty",
                "mark": "x",
                "first_load_case": "0",
                "last_load_case": "0",
                "load_cases": 1,
                "max_offset_mm": float("nan"),
                "swapped_with": None,
            },
        ],
    )


def long_sweep(n: int, *, seed: int = 0, parts: int = 5, marks: int = 4, joints: int = 7) -> Result:
    """A result of ``n`` load cases of random numbers with NaN holes (built with numpy, fast)."""
    rng = np.random.default_rng(seed)
    cases = tuple(f"fz{k}_rack{k % 81 - 40}" for k in range(n))

    def holes(shape, scale):
        values = rng.normal(scale=scale, size=shape)
        values[rng.random(shape) < 0.01] = np.nan
        return values

    fits = [
        PartFit(
            name=f"part {p}",
            marks=tuple(str(k + 1) for k in range(marks)),
            n_load_cases=n,
            rms_fit_residual_mm=0.03,
            max_fit_residual_mm=0.1,
            mark_residuals_mm=np.abs(holes((n, marks), 0.03)),
            reference_marks_mm=rng.uniform(-500, 500, (marks, 3)),
        )
        for p in range(parts)
    ]
    found = [
        JointResult(
            name=f"joint {j}",
            type="spherical_translational" if j % 2 else "spherical",
            parts=(f"part {j % parts}", f"part {(j + 1) % parts}"),
            location=rng.uniform(-500, 500, 3),
            axis=np.array([0.0, 1.0, 0.0]) if j % 2 else None,
            residuals_mm=np.abs(holes(n, 0.05)),
            trajectory_mm=holes((n, 3), 50.0),
            extra={"travel_mm": holes(n, 40.0), "solver": "default"} if j % 2 else {},
            uncertainty=JointUncertainty(
                "first_order",
                0.02,
                covariance((0.2, 0.1, 0.05), j),
                axis_sigma_deg=0.05 if j % 2 else None,
                axis_cone_95_deg=0.12 if j % 2 else None,
            ),
        )
        for j in range(joints)
    ]
    return Result(
        mechanism="sweep",
        source="sweep.csv",
        reference_load_case=cases[0] if cases else "",
        load_cases=cases,
        noise_mm=0.02,
        noise_source="given by the user",
        parts=fits,
        joints=found,
    )


# ---------------------------------------------------------------------------------- equality
def _same(a, b, where: str) -> None:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        assert isinstance(a, np.ndarray) and isinstance(b, np.ndarray), (where, type(a), type(b))
        assert a.shape == b.shape, (where, a.shape, b.shape)
        # what a file keeps: infinity is written as null and read back as NaN
        x, y = (np.where(np.isinf(v), np.nan, v) if v.dtype.kind == "f" else v for v in (a, b))
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), (where, a, b)
    elif isinstance(a, dict):
        assert isinstance(b, dict) and list(a) == list(b), (where, a, b)
        for key in a:
            _same(a[key], b[key], f"{where}[{key!r}]")
    elif isinstance(a, list | tuple):
        assert isinstance(b, type(a)) and len(a) == len(b), (where, a, b)
        for k, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{where}[{k}]")
    elif isinstance(a, float) and not math.isfinite(a):
        assert isinstance(b, float) and math.isnan(b), (where, a, b)
    else:
        assert type(a) is type(b) and a == b, (where, a, b)


def _uncertainty_fields(u: JointUncertainty | None):
    if u is None:
        return None
    return {key: getattr(u, key) for key in ("method", "noise_mm", "covariance_mm2", "axis_sigma_deg",
            "axis_cone_95_deg", "axis2_sigma_deg", "axis2_cone_95_deg", "draws")}  # fmt: skip


def normalised(result: Result) -> dict:
    """Every field of a result as plain values (what a file must keep), for :func:`_same`."""

    def free(v):  # a free-form value as a file keeps it
        if v is None:
            return math.nan
        if isinstance(v, dict):
            return {k: free(x) for k, x in v.items()}
        if isinstance(v, list | tuple) or (isinstance(v, np.ndarray) and v.ndim != 1):
            return [free(x) for x in (v.tolist() if isinstance(v, np.ndarray) else v)]
        if isinstance(v, np.bool_):
            return bool(v)
        return float(v) if isinstance(v, np.floating) else int(v) if isinstance(v, np.integer) else v

    def extra(values: dict) -> dict:
        return {k: v if isinstance(v, np.ndarray) and v.ndim == 1 else free(v) for k, v in values.items()}

    return {
        "top": [result.mechanism, result.source, result.reference_load_case, result.load_cases,
                float(result.noise_mm), result.noise_source, result.warnings, result.outliers,
                result.outlier_runs,
                result.uncertainty_method, result.kind, free(result.simulation)],
        "parts": [[p.name, p.marks, p.n_load_cases, float(p.rms_fit_residual_mm),
                   float(p.max_fit_residual_mm), np.asarray(p.mark_residuals_mm, float),
                   np.asarray(p.reference_marks_mm, float)]
                  for p in result.parts],
        "joints": [[j.name, j.type, j.parts, j.location, j.axis, j.axis2, float(j.rms_residual_mm),
                    float(j.max_residual_mm), np.asarray(j.singular_values, float), j.well_determined,
                    j.notes, np.asarray(j.residuals_mm, float), np.asarray(j.trajectory_mm, float),
                    extra(j.extra), _uncertainty_fields(j.uncertainty), _uncertainty_fields(j.monte_carlo),
                    j.n_load_cases, j.systematic_mm, j.axis_systematic_deg, j.error_95_mm,
                    j.axis_error_95_deg]
                   for j in result.joints],
    }  # fmt: skip


def assert_same_result(a: Result, b: Result) -> None:
    """Every field of ``a`` and ``b`` equal, NaN where NaN (infinity in ``a`` is NaN in ``b``).

    ``extra`` of ``a`` is taken as a file keeps it: numpy scalars as Python numbers, arrays other
    than (L,) as nested lists, None as NaN.
    """
    _same(normalised(a), normalised(b), "result")
