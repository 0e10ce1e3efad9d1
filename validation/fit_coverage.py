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

``docs/validation.md`` ("Do the fit's intervals hold the truth?") quotes what it prints; at
several seconds a fit it is not re-run by CI (``tests/fit/test_coverage.py`` checks a cheaper
case on hardpoints' simulator).
"""

from __future__ import annotations

import argparse
import copy
import time

import numpy as np

NOISE_MM = 0.025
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


def source_data(source: str, model):
    """The noise-free measurement and its loads: Exudyn's corner or hardpoints' simulator."""
    from hardpoints import sim
    from hardpoints.fit import Loads

    if source == "exudyn":
        from exudyn_corner import measurement_of, paper_load_cases, simulate_corner

        corner = simulate_corner(paper_load_cases(), rod_spin="universal")
        loads = Loads(corner.labels, {"fz": corner.loads[:, 0], "rack": corner.loads[:, 1]})
        return measurement_of(corner), loads
    simulation = sim.simulate(
        model, fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0], body_motion=True, seed=0
    )
    return simulation.measurement, Loads.from_simulation(simulation)


def draws(source: str, count: int, *, first_order: bool = False) -> dict[str, np.ndarray]:
    """Fit ``count`` noisy copies of the marks.

    Returns
    -------
    dict
        ``names`` (P,), ``true`` (P,), ``values``, ``sigmas`` (D, P), ``low``, ``high`` (D, P) the
        ends of ``interval_95``, ``determined`` (D, P) bool, ``covariance`` (D, P, P), ``chi_square``
        (D,) the truth's (``FitResult.chi_square``), ``seconds`` (D,).
    """
    import hardpoints.fit._curvature as second_order
    from hardpoints import Measurement
    from hardpoints.fit import fit, free_parameters

    model = mcpherson_intrinsic()
    parameters = free_parameters(model)
    clean, loads = source_data(source, model)
    kept = second_order.DIRECTIONS
    second_order.DIRECTIONS = 0 if first_order else kept
    keys = ("values", "sigmas", "low", "high", "determined", "covariance", "chi_square", "seconds")
    out: dict[str, list] = {k: [] for k in keys}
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source", choices=("exudyn", "hardpoints"), default="exudyn")
    parser.add_argument("--draws", type=int, default=100)
    parser.add_argument("--first-order", action="store_true", help="the Gauss-Newton covariance alone")
    args = parser.parse_args()
    data = draws(args.source, args.draws, first_order=args.first_order)
    exudyn = args.source == "exudyn"
    marks = "Exudyn's marks (rod on a universal joint)" if exudyn else "hardpoints.sim's marks"
    covariance = "first-order covariance" if args.first_order else "covariance with its second-order term"
    title = (
        f"fit coverage on {marks}: mcpherson, intrinsic bushings, 25 parameters, paper's 9 load cases, "
        f"{NOISE_MM} mm, {args.draws} draws (seeds {SEED}-{SEED + args.draws - 1}), {covariance}; "
        f"fraction of the draws where a parameter is determined whose truth lies in its 95% interval"
    )
    print(table(data, title))
    print(f"median time per fit {np.median(data['seconds']):.1f} s")


if __name__ == "__main__":
    main()
