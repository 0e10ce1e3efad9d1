"""Do the elastokinematic fit's 95% intervals hold the truth? Coverage over noise draws (issue 19).

    python validation/fit_coverage.py [--source exudyn|hardpoints] [--draws 100] [--first-order]

The built-in ``mcpherson``, every bushing on the ``intrinsic`` law (Exudyn's), its 25 free
parameters, the paper's 9 load cases, 0.025 mm of Gaussian noise on every coordinate, one fit per
draw started from the design (every start reaches the same optimum: ``exudyn_fit.py``). The marks
are Exudyn's (``--source exudyn``, the rod on a universal joint; ``validation/exudyn_corner.py``)
or hardpoints' simulator's (``--source hardpoints``: no model error at all; body motion on). The
truth is the design's parameter values. Per parameter, over the draws where the fit calls it
determined:

- ``sigma``: the fraction whose truth lies in ``value +- 1.96 sigma``;
- ``interval``: the fraction whose truth lies in ``interval_95`` (for a stiffness or a rate the
  interval of its compliance, ``docs/fit.md``);
- the median of ``|error| / sigma``, and the mean and standard deviation of ``error / sigma``.

Then the joint chi-square of the determined block, ``e^T C^-1 e`` over the determined parameters,
with the fit's ``covariance`` (in the parameters' units) and with ``FitResult.chi_square`` (a
stiffness by its logarithm): its median per degree of freedom and the fraction of the draws inside
the 95% region. ``--first-order`` fits with the Gauss-Newton covariance alone (the second-order
term of ``hardpoints/fit/_curvature.py`` off): the fit before issue 19's coverage work.

Last, issue 19's aims against what the noise allows (:func:`aims_table`): per joint of
:data:`AIMS` (the two lower bushings' centres, the top mount, the strut axis) the RMSE over the
draws of the located joint's error (the fit's ``joints``, against Exudyn's joint markers or the
simulation's truth), the root mean square of the fit's 1-sigma per coordinate and of its
``sqrt(tr C)`` (what an unbiased estimate at its Cramer-Rao bound has as its RMSE), and the
fraction of the draws within the aim.

``docs/validation.md`` ("Do the fit's intervals hold the truth?", "Issue 19's aims against the
noise") quotes what it prints; at several seconds a fit it is not re-run by CI
(``tests/fit/test_coverage.py`` checks a cheaper case on hardpoints' simulator;
``tests/validation/test_exudyn_corner.py`` compares both tables with ``HARDPOINTS_LONG_DOCS=1``).
"""

from __future__ import annotations

import argparse
import copy
import time

import numpy as np

NOISE_MM = 0.025
#: The draws of a run (``--draws``).
DRAWS = 100
#: The noise of draw ``k`` is ``default_rng(SEED + k)``.
SEED = 1000
#: The draws outside the joint region listed at most.
SHOWN = 8
#: The 1.96 of a two-sided 95% interval.
Z95 = 1.959963984540054


def mcpherson_intrinsic():
    """The built-in ``mcpherson``, every bushing on the intrinsic law."""
    from hardpoints.io.model import model_from_document, read_model

    document = copy.deepcopy(read_model("mcpherson").document)
    for table in document["bushings"]:
        table["law"] = "intrinsic"
    return model_from_document(document, source="mcpherson, intrinsic bushings (validation/fit_coverage.py)")


#: Issue 19's aims on Exudyn's marks (the paper's protocol, 0.025 mm): the fit's joint (its
#: ``[[mechanism]]`` name), what of it, the aim (mm for a centre, degrees for the axis), and the
#: joint of Exudyn's truth it is (``exudyn_corner.simulate_corner(...).truth``).
AIMS = (
    ("bushing_B", "centre", 0.3, "bushing_front"),
    ("bushing_A", "centre", 0.3, "bushing_rear"),
    ("strut", "centre", 0.5, "strut"),
    ("strut", "axis", 0.05, "strut"),
)


def source_data(source: str, model):
    """The noise-free measurement, its loads, and the truth of the joints of :data:`AIMS`.

    Returns
    -------
    measurement : Measurement
    loads : Loads
    truth : dict of str to (ndarray (3,) mm, ndarray (3,) or None)
        Per joint of the fit's ``[[mechanism]]`` named in :data:`AIMS`: its location and axis in the
        reference load case, in the frame the fit reports its joints in (the CMM frame of the
        reference case): Exudyn's markers (``--source exudyn``), or the simulation's truth.
    """
    from hardpoints import sim
    from hardpoints.fit import Loads

    if source == "exudyn":
        from exudyn_corner import measurement_of, paper_load_cases, simulate_corner

        corner = simulate_corner(paper_load_cases(), rod_spin="universal")
        loads = Loads(corner.labels, {"fz": corner.loads[:, 0], "rack": corner.loads[:, 1]})
        ref = corner.reference_index
        truth = {}
        for name, _, _, exudyn in AIMS:
            joint = corner.truth[exudyn]
            truth[name] = (joint.location[ref], None if joint.axis is None else joint.axis[ref])
        return measurement_of(corner), loads, truth
    simulation = sim.simulate(
        model, fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0], body_motion=True, seed=0
    )
    truth = {
        name: (simulation.truth.joint(name).location, simulation.truth.joint(name).axis)
        for name, _, _, _ in AIMS
    }
    return simulation.measurement, Loads.from_simulation(simulation), truth


def _joint_errors(result, truth) -> dict[str, np.ndarray]:
    """Per row of :data:`AIMS` of one fit: the error and the fit's covariance (or the axis's sigma).

    A centre: ``(e (3,) mm, C (3, 3) mm^2)`` flattened to 12 numbers; the axis: its angle to the
    true axis (degrees, the sign of neither axis counted) and the fit's ``axis_sigma_deg`` (the root
    of its two tilt variances: the angular counterpart of ``sqrt(tr C)``).
    """
    out = {}
    for name, kind, _, _ in AIMS:
        joint = result.joint(name)
        location, axis = truth[name]
        if kind == "centre":
            error = joint.location - location
            out[f"{name}.{kind}"] = np.concatenate([error, joint.uncertainty.covariance_mm2.reshape(-1)])
        else:
            cosine = abs(float(joint.axis @ axis)) / (np.linalg.norm(joint.axis) * np.linalg.norm(axis))
            out[f"{name}.{kind}"] = np.array(
                [np.degrees(np.arccos(min(cosine, 1.0))), joint.uncertainty.axis_sigma_deg]
            )
    return out


def draws(source: str, count: int, *, first_order: bool = False) -> dict[str, np.ndarray]:
    """Fit ``count`` noisy copies of the marks.

    Returns
    -------
    dict
        ``names`` (P,), ``true`` (P,), ``values``, ``sigmas`` (D, P), ``low``, ``high`` (D, P) the
        ends of ``interval_95``, ``determined`` (D, P) bool, ``covariance`` (D, P, P), ``chi_square``
        (D,) the truth's (``FitResult.chi_square``), ``seconds`` (D,); and per row of :data:`AIMS`,
        ``<joint>.centre`` (D, 12): the located joint's error (mm) and covariance (mm^2, flattened),
        ``<joint>.axis`` (D, 2): the axis's error and its ``axis_sigma_deg`` (degrees).
    """
    import hardpoints.fit._curvature as second_order
    from hardpoints import Measurement
    from hardpoints.fit import fit, free_parameters

    model = mcpherson_intrinsic()
    parameters = free_parameters(model)
    clean, loads, truth = source_data(source, model)
    kept = second_order.DIRECTIONS
    second_order.DIRECTIONS = 0 if first_order else kept
    keys = ("values", "sigmas", "low", "high", "determined", "covariance", "chi_square", "seconds")
    out: dict[str, list] = {k: [] for k in keys + tuple(f"{name}.{kind}" for name, kind, _, _ in AIMS)}
    try:
        for k in range(count):
            noise = np.random.default_rng(SEED + k).normal(0.0, NOISE_MM, clean.points.shape)
            points = clean.points + noise
            measurement = Measurement(
                points, clean.load_cases, clean.parts, clean.marks, clean.reference, clean.source
            )
            start = time.perf_counter()
            result = fit(measurement, model, loads)
            out["seconds"].append(time.perf_counter() - start)
            out["values"].append(result.values)
            out["sigmas"].append(result.sigmas)
            out["low"].append([p.interval_95[0] for p in result.parameters])
            out["high"].append([p.interval_95[1] for p in result.parameters])
            out["determined"].append([p.determined for p in result.parameters])
            out["covariance"].append(result.covariance)
            out["chi_square"].append(result.chi_square(parameters.values(model))[0])
            for key, row in _joint_errors(result, truth).items():
                out[key].append(row)
    finally:
        second_order.DIRECTIONS = kept
    arrays = {k: np.array(v) for k, v in out.items()}
    arrays["names"] = np.array(parameters.names)
    arrays["true"] = parameters.values(model)
    return arrays


def table(data: dict[str, np.ndarray], title: str) -> str:
    """The coverage table of :func:`draws`' output."""
    from scipy.stats import chi2

    true, values, sigmas, determined = data["true"], data["values"], data["sigmas"], data["determined"]
    error = values - true
    lines = [
        title,
        f"{'parameter':<18} {'determined':>10} {'sigma':>6} {'interval':>8} {'median |z|':>10} "
        f"{'mean z':>7} {'std z':>6}",
    ]
    for i, name in enumerate(data["names"]):
        d = determined[:, i]
        if not d.any():
            lines.append(f"{name:<18} {0:>10d}")
            continue
        z = error[d, i] / sigmas[d, i]
        inside = (data["low"][d, i] <= true[i]) & (true[i] <= data["high"][d, i])
        lines.append(
            f"{name:<18} {int(d.sum()):>10d} {np.mean(np.abs(z) <= Z95):>6.2f} {inside.mean():>8.2f} "
            f"{np.median(np.abs(z)):>10.2f} {z.mean():>+7.2f} {z.std():>6.2f}"
        )
    linear, dof = [], []
    for e, C, d in zip(error, data["covariance"], determined, strict=True):
        linear.append(float(e[d] @ np.linalg.solve(C[np.ix_(d, d)], e[d])))
        dof.append(int(d.sum()))
    dof = np.array(dof)
    for label, statistic in (
        ("in the parameters' units (covariance)", np.array(linear)),
        ("stiffnesses by their logarithm (chi_square)", data["chi_square"]),
    ):
        median, inside = np.median(statistic / dof), np.mean(statistic <= chi2.ppf(0.95, dof))
        lines.append(
            f"joint chi-square of the determined block, {label}: median {median:.2f} per degree of "
            f"freedom, {inside:.2f} of the draws inside the 95% region"
        )
    outside = data["chi_square"] > chi2.ppf(0.95, dof)
    loose = outside & ~determined.all(axis=1)
    worst = []
    for n in np.flatnonzero(outside & ~loose):
        z = np.abs(error[n] / sigmas[n])
        worst.append(f"{data['names'][np.argmax(z)]} {z.max():.1f}")
    shown = ", ".join(worst[:SHOWN]) + (", ..." if len(worst) > SHOWN else "")
    lines.append(
        f"outside the joint region (chi_square): {int(outside.sum())} draws, {int(loose.sum())} of them "
        f"with a parameter not determined; in the others the largest |error| / sigma: {shown}"
    )
    return "\n".join(lines)


def aims_table(data: dict[str, np.ndarray], title: str) -> str:
    """Issue 19's aims against what the noise allows: per row of :data:`AIMS`, over the draws.

    ``RMSE``: the root mean square of the located joint's error (the length of a centre's error
    vector, mm; the axis's angle, degrees); ``1-sigma``: the root mean square over the draws of the
    fit's 1-sigma per coordinate, ``sqrt(tr C / 3)`` (per tilt for the axis,
    ``axis_sigma_deg / sqrt(2)``); ``sqrt(tr C)``: the root mean square of the fit's 3D sigma (the
    axis's ``axis_sigma_deg``), the RMSE an unbiased estimate at its Cramer-Rao bound has; the
    fraction of the draws within the aim.
    """
    lines = [
        title,
        f"{'joint':<22} {'aim':>6} {'RMSE':>7} {'1-sigma':>7} {'sqrt(tr C)':>10} {'RMSE/sqrt(tr C)':>15} "
        f"{'within aim':>10}",
    ]
    for name, kind, aim, _ in AIMS:
        rows = data[f"{name}.{kind}"]
        if kind == "centre":
            error = np.linalg.norm(rows[:, :3], axis=1)
            variance = np.trace(rows[:, 3:].reshape(-1, 3, 3), axis1=1, axis2=2)  # tr C per draw
            label, unit, dims = f"{name} centre", "mm", 3
        else:
            error, variance = rows[:, 0], rows[:, 1] ** 2
            label, unit, dims = f"{name} axis", "deg", 2
        rmse, bound = np.sqrt(np.mean(error**2)), np.sqrt(np.mean(variance))
        lines.append(
            f"{label + ' ' + unit:<22} {aim:>6.3g} {rmse:>7.3f} {bound / np.sqrt(dims):>7.3f} {bound:>10.3f} "
            f"{rmse / bound:>15.2f} {np.mean(error <= aim):>10.2f}"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source", choices=("exudyn", "hardpoints"), default="exudyn")
    parser.add_argument("--draws", type=int, default=DRAWS)
    parser.add_argument("--first-order", action="store_true", help="the Gauss-Newton covariance alone")
    args = parser.parse_args()
    data = draws(args.source, args.draws, first_order=args.first_order)
    print(table(data, coverage_title(args.source, args.draws, args.first_order)))
    print(f"median time per fit {np.median(data['seconds']):.1f} s")
    print()
    print(aims_table(data, aims_title(args.source, args.draws, args.first_order)))


def _marks(source: str) -> str:
    return "Exudyn's marks (rod on a universal joint)" if source == "exudyn" else "hardpoints.sim's marks"


def _covariance(first_order: bool) -> str:
    return "first-order covariance" if first_order else "covariance with its second-order term"


def coverage_title(source: str, count: int, first_order: bool = False) -> str:
    """The first line of :func:`table`'s output for ``--source``, ``--draws`` and ``--first-order``."""
    return (
        f"fit coverage on {_marks(source)}: mcpherson, intrinsic bushings, 25 parameters, paper's 9 load "
        f"cases, {NOISE_MM} mm, {count} draws (seeds {SEED}-{SEED + count - 1}), {_covariance(first_order)}; "
        f"fraction of the draws where a parameter is determined whose truth lies in its 95% interval"
    )


def aims_title(source: str, count: int, first_order: bool = False) -> str:
    """The first line of :func:`aims_table`'s output for ``--source``, ``--draws`` and ``--first-order``."""
    return (
        f"issue 19's aims against the noise on {_marks(source)}, {NOISE_MM} mm, {count} draws, "
        f"{_covariance(first_order)}: "
        "per joint the RMSE of the fit's error, the root mean square of its 1-sigma per coordinate and "
        "of its sqrt(tr C), and the fraction of the draws within the aim (mm; the axis in degrees)"
    )


if __name__ == "__main__":
    main()
