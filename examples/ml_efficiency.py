"""Is the joint-constrained maximum likelihood efficient? Its error against the Cramer-Rao bound,
beside today's closed-form estimate, on exact two-part constructions with fresh noise.

    python examples/ml_efficiency.py [--draws-a 500] [--draws-b 500] [--kinds spherical,revolute]

For every ideal joint type, one exact construction (hardpoints.testing.two_part_scene) is measured
again and again with fresh Gaussian noise, and each copy is estimated twice: by the maximum
likelihood (hardpoints.likelihood.fit_joint, which identify's default runs on a joint of two parts)
and by the closed form (hardpoints.identify with estimator="closed_form", its first-order 95%
region). The bound is the Cramer-Rao bound at the true joint
(hardpoints.likelihood.cramer_rao_bound; the true poses are the pose fits of the noise-free marks).

(a) the paper's protocol: 9 load cases, 0.02 mm, the motions two_part_scene makes (up to 10 degrees):
    RMSE / CRB (sqrt of the mean squared error over sqrt(trace CRB)) and the share of draws whose
    95% region (chi-square: 3 dof for a location, 2 for the prismatic direction) holds the truth.
(b) tracking: 2000 load cases of small motions (up to 3 degrees) at 0.2 mm: the median error over
    the median the bound predicts (of |e| for e ~ N(0, CRB)), the mean shift over the bound's sigma
    in its direction (sqrt(m^T CRB^-1 m)), and the coverage.

The point of a revolute or cylindrical axis compared is the one nearest the centroid of the noisy
reference marks (the closed form's choice; the ML is given the same point). The prismatic joint is
compared on its direction (rad). Times are per estimate, on the same data, in the same run. The ML's
95% share is of the draws it determines (its verdict; "ML undet." counts the others). The tables
are docs/likelihood.md's ("Efficiency per joint type"; tests/test_ml_efficiency.py compares them
under HARDPOINTS_LONG_DOCS=1: an hour of CPU for (b)).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import hardpoints as hp
from hardpoints.joints import JOINT_TYPES, Params
from hardpoints.kinematics import fit_poses, relative_motion
from hardpoints.likelihood import ML_TYPES, cramer_rao_bound, fit_joint
from hardpoints.testing import two_part_scene

CHI2_95 = {2: 5.991464547107979, 3: 7.814727903251178}


def true_bound(kind, measurement, truth, sigma):
    """The Cramer-Rao bound at the true joint of a noise-free construction."""
    points = measurement.points
    fit = fit_poses(points[0][None], points)
    R, t = fit.R_world_part, fit.t_world_part
    R_1_2, t_1_2 = relative_motion(R[:, 0], t[:, 0], R[:, 1], t[:, 1])
    pick = lambda key: None if truth[key] is None else np.asarray(truth[key], dtype=float)[None]  # noqa: E731
    params = Params(pick("location"), axis=pick("axis"), axis2=pick("axis2"))
    near = points[0].reshape(-1, 3).mean(axis=0)
    return cramer_rao_bound(
        kind, points[0], R[:, 0], t[:, 0], R_1_2, t_1_2, params, sigma_mm=sigma, near=near
    )


def true_target(kind, truth, near):
    """What an estimate is compared with: the location (the axis point nearest ``near``), or the axis."""
    if truth["location"] is None:
        return truth["axis"]
    if JOINT_TYPES[kind].location_on_axis:
        u = truth["axis"]
        return truth["location"] + ((near - truth["location"]) @ u) * u
    return truth["location"]


def run(kind, sigma, draws, seed, **scene):
    """Errors and 95% verdicts of both estimators over ``draws`` noisy copies of one construction."""
    base, mechanism, truth = two_part_scene(kind, np.random.default_rng(100), **scene)
    bound = true_bound(kind, base, truth, sigma)
    name = "location" if truth["location"] is not None else "axis"
    C = bound.covariance.block(name)
    rng = np.random.default_rng(seed)
    out = {"ml": [], "cf": [], "ml_in": 0, "ml_determined": 0, "cf_in": 0, "ml_time": 0.0, "cf_time": 0.0,
           "rejected": 0, "converged": 0, "iterations": []}  # fmt: skip
    for _ in range(draws):
        points = base.points + rng.normal(scale=sigma, size=base.points.shape)
        near = points[0].reshape(-1, 3).mean(axis=0)  # the closed form's reference point
        target = true_target(kind, truth, near)
        start = time.perf_counter()
        ml = fit_joint(kind, points, sigma_mm=sigma, near=near)
        middle = time.perf_counter()
        cf = hp.identify(
            hp.Measurement(points, base.load_cases, base.parts, base.marks), mechanism, noise_mm=sigma,
            estimator="closed_form",
        )  # fmt: skip
        out["ml_time"] += middle - start
        out["cf_time"] += time.perf_counter() - middle
        joint = cf.joints[0]
        out["rejected"] += ml.model_test.rejected
        out["converged"] += ml.converged
        out["iterations"].append(ml.iterations)
        ml_value = getattr(ml.params, name)[0]
        cf_value = getattr(joint, name)
        if name == "axis":
            ml_value = ml_value if ml_value @ target > 0 else -ml_value
            cf_value = cf_value if cf_value @ target > 0 else -cf_value
        e_ml, e_cf = ml_value - target, cf_value - target
        out["ml"].append(e_ml)
        out["cf"].append(e_cf)
        out["ml_determined"] += ml.determined
        if ml.determined:
            chi2 = e_ml @ np.linalg.pinv(ml.covariance.block(name)) @ e_ml
            out["ml_in"] += chi2 <= CHI2_95[3 if name == "location" else 2]
        if name == "location":
            out["cf_in"] += e_cf @ np.linalg.solve(joint.covariance_mm2, e_cf) <= CHI2_95[3]
        else:
            angle = np.degrees(np.arctan2(np.linalg.norm(np.cross(cf_value, target)), cf_value @ target))
            out["cf_in"] += angle <= joint.uncertainty.axis_cone_95_deg
    out["ml"], out["cf"] = np.array(out["ml"]), np.array(out["cf"])
    return out, C, name


def covered(out, k, draws):
    """The share of the draws whose 95% region holds the truth, of those the estimator determines
    (the ML's verdict; the closed form reports a region in every draw)."""
    determined = out["ml_determined"] if k == "ml" else draws
    return out[k + "_in"] / determined if determined else float("nan")


def paper_case(kinds, draws, say=print):
    """Table (a), one line at a time through ``say``; returns the times per estimate."""
    say(f"(a) 9 load cases, 0.02 mm, {draws} draws per type")
    say(f"{'type':<24} {'compared':>9} {'CRB mm|rad':>11}  {'ML RMSE/CRB':>11} {'ML 95%':>7} "
          f"{'ML undet.':>9}  "
          f"{'CF RMSE/CRB':>11} {'CF 95%':>7}  {'ML model test rejects':>21}  "
          f"{'ML converged':>12}")  # fmt: skip
    times = []
    for kind in kinds:
        out, C, name = run(kind, 0.02, draws, 200)
        crb = np.sqrt(np.trace(C))
        rmse = {k: np.sqrt(np.mean(np.sum(out[k] ** 2, axis=1))) / crb for k in ("ml", "cf")}
        say(f"{kind:<24} {name:>9} {crb:>11.3g}  {rmse['ml']:>11.3f} {covered(out, 'ml', draws):>7.1%} "
              f"{draws - out['ml_determined']:>9}  "
              f"{rmse['cf']:>11.3f} {covered(out, 'cf', draws):>7.1%}  {out['rejected']:>12} of {draws:<5}  "
              f"{out['converged']:>5} of {draws:<5}")  # fmt: skip
        times.append((kind, out["ml_time"] / draws, out["cf_time"] / draws))
    return times


def predicted_median(C, rng, n=200_000):
    """The median of |e| for e ~ N(0, C) (sampled)."""
    values, vectors = np.linalg.eigh(C)
    e = rng.normal(size=(n, len(C))) * np.sqrt(np.clip(values, 0, None)) @ vectors.T
    return float(np.median(np.linalg.norm(e, axis=1)))


def tracking_case(kinds, draws, say=print):
    """Table (b), one line at a time through ``say``; returns the times per estimate."""
    say(f"(b) 2000 load cases of small motions (up to 3 degrees), 0.2 mm, {draws} draws per type")
    say(f"{'type':<24} {'CRB median':>10}  {'ML median/CRB':>13} {'ML shift/sigma':>14} "
          f"{'ML 95%':>7} {'ML undet.':>9}  {'CF median/CRB':>13} {'CF shift/sigma':>14} {'CF 95%':>7}  "
          f"{'ML model test rejects':>21}")  # fmt: skip
    times = []
    for kind in kinds:
        out, C, _ = run(kind, 0.2, draws, 300, n_cases=2000, max_angle_deg=3.0)
        median = predicted_median(C, np.random.default_rng(1))
        C_inv = np.linalg.pinv(C)
        cells = []
        for k in ("ml", "cf"):
            m = out[k].mean(axis=0)
            cells.append(f"{np.median(np.linalg.norm(out[k], axis=1)) / median:>13.3f} "
                         f"{np.sqrt(m @ C_inv @ m):>14.3f} {covered(out, k, draws):>7.1%}")  # fmt: skip
        undetermined = f"{draws - out['ml_determined']:>9}"
        say(f"{kind:<24} {median:>10.3g}  {cells[0]} {undetermined}  {cells[1]}  "
              f"{out['rejected']:>12} of {draws:<5}")  # fmt: skip
        times.append((kind, out["ml_time"] / draws, out["cf_time"] / draws))
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws-a", type=int, default=500, help="draws per type at 9 load cases (0: skip)")
    parser.add_argument(
        "--draws-b", type=int, default=500, help="draws per type at 2000 load cases (0: skip)"
    )
    parser.add_argument("--kinds", default=",".join(ML_TYPES), help="joint types, comma-separated")
    args = parser.parse_args()
    kinds = args.kinds.split(",")
    times_a = paper_case(kinds, args.draws_a) if args.draws_a else []
    times_b = tracking_case(kinds, args.draws_b) if args.draws_b else []
    print("time per estimate, s (ML: fit_joint with its covariance and model test; CF: closed-form identify)")
    for label, times in (("9 load cases", times_a), ("2000 load cases", times_b)):
        for kind, ml, cf in times:
            print(f"  {label:<16} {kind:<24} ML {ml:.4f}  CF {cf:.4f}  ratio {ml / cf:.1f}")


if __name__ == "__main__":
    main()
