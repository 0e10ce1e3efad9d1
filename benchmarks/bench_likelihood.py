"""``identify`` with the maximum-likelihood estimator (its ideal joints solved together, and
``--pairwise``) against the closed form, side by side.

    python benchmarks/bench_likelihood.py [--repeat 20] [--quick] [--profile] [--sizes 9,1000]

The pseudo-McPherson corner (``hardpoints.testing.pseudo_mcpherson``: 7 joints, 4 of them ideal
and fitted by ``fit_joint``, 0.02 mm noise) at 9 load cases (its 9 positions) and as a sweep of
100 to 8000 load cases (``sweep_positions``): ``hp.identify`` with the closed form and with
``estimator="maximum_likelihood"`` (the default: the corner's four ideal joints, a tree, solved
together by ``fit_mechanism``; and ``together=False``, ``--pairwise``: each from its two parts),
with the first-order uncertainty and without it (``uncertainty="none"``), the three timed in
alternation on the same data so that the machine's load falls on all. Times are medians of
``repeat`` triples of calls (fewer from 1000 load cases on); the ratios are each ML over the
closed form. Over the sweep, the exponent ``k`` of
``time ~ load cases^k`` (a least-squares line through the logarithms of the sizes and the times
of this run), of the ML (together) and of the closed form, and the ratio at 2000 load cases over
the ratio at 100: whether the ML is as linear in the load cases as the closed form.

``--sizes``: only these load cases (the sweep's figures over those above 9, when 100 and 2000 are
among them). ``--quick``: up to 2000 load cases, one timed triple of calls from 1000 on and no
warm-up there (the smaller sizes, run first, have warmed every path; at 2000 load cases a warm-up
costs as much as the timed triple).

With ``--profile``, the functions of the likelihood that take the most cumulative time under
``cProfile``, at 9 and at 2000 load cases (the profiler slows Python-heavy code more than numpy).
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time

import numpy as np
from common import Line, machine, print_table

import hardpoints as hp
from hardpoints.testing import pseudo_mcpherson, sweep_positions

ML = "maximum_likelihood"

#: Load cases of the corner: its 9 positions, then the sweep over which the exponent is fitted.
SIZES = (9, 100, 500, 1000, 2000, 8000)

#: ``--quick`` (and ``benchmarks/run.py --quick``): the sweep stops at 2000 load cases.
QUICK_SIZES = (9, 100, 500, 2000)

#: The aims of issue 18: the whole identify with the maximum likelihood at 9 load cases within
#: this factor of the closed form's; its time linear in the load cases (an exponent up to this
#: over the sweep); its ratio to the closed form at 2000 load cases no worse than at 100.
AIM = 2.0
EXPONENT_AIM = 1.1
GROWTH = (100, 2000)


def corner(n_cases: int) -> tuple[hp.Measurement, hp.Mechanism]:
    """The corner at its 9 positions, or swept over ``n_cases``, with 0.02 mm noise."""
    rng = np.random.default_rng(1)
    if n_cases == 9:
        scene = pseudo_mcpherson(rng, noise_mm=0.02)
    else:
        travel, rack = sweep_positions(n_cases)
        scene = pseudo_mcpherson(rng, noise_mm=0.02, travel=travel, rack_travel=rack)
    return scene.measurement, scene.mechanism


#: The three timed, in the order of their columns.
ESTIMATORS = (
    ("closed_form", {"estimator": "closed_form"}),
    ("pairwise", {"together": False}),
    ("together", {}),
)


def side_by_side(
    measurement, mechanism, uncertainty: str, calls: int, warm_up: bool = True
) -> tuple[float, float, float]:
    """Median seconds of the closed form, the ML pairwise and the ML together, called in
    alternation (after a warm-up, unless ``warm_up`` is false)."""
    times: dict[str, list[float]] = {name: [] for name, _ in ESTIMATORS}
    for _, options in ESTIMATORS if warm_up else ():
        hp.identify(measurement, mechanism, uncertainty=uncertainty, **options)
    for _ in range(max(1, calls)):
        for name, options in ESTIMATORS:
            start = time.perf_counter()
            hp.identify(measurement, mechanism, uncertainty=uncertainty, **options)
            times[name].append(time.perf_counter() - start)
    cf, pairwise, together = (float(np.median(times[name])) for name, _ in ESTIMATORS)
    return cf, pairwise, together


def calls_at(n_cases: int, repeat: int, quick: bool) -> int:
    """Timed triples of calls at ``n_cases``: ``repeat`` below 1000 load cases, fewer above."""
    if n_cases < 1000:
        return repeat
    most = (1 if quick else 5) if n_cases < 5000 else (1 if quick else 3)
    return max(1, min(repeat, most))


def exponent(sizes: tuple[int, ...], seconds: list[float]) -> float:
    """``k`` of ``seconds ~ sizes^k``: the slope of the least-squares line through the logarithms."""
    return float(np.polyfit(np.log(sizes), np.log(seconds), 1)[0])


def run(repeat: int, quick: bool, sizes: tuple[int, ...] | None = None) -> list[Line]:
    if sizes is None:
        sizes = QUICK_SIZES if quick else SIZES
    sweep = tuple(n for n in sizes if n > 9)
    print(
        "identify on the pseudo-McPherson corner (7 joints, 4 by maximum likelihood), 0.02 mm noise, "
        f"median of {repeat} (1,000 cases and more: fewer); ML: together, ML pairwise: --pairwise:"
    )
    print(
        f"  {'load cases':>10}  {'uncertainty':<12} {'closed form ms':>14} {'ML pairwise ms':>14} "
        f"{'ratio':>6} {'ML ms':>10} {'ratio':>6}"
    )
    lines, times = [], {}
    for n_cases in sizes:
        measurement, mechanism = corner(n_cases)
        for uncertainty in ("first_order", "none"):
            calls, warm_up = calls_at(n_cases, repeat, quick), not (quick and n_cases >= 1000)
            cf, pw, ml = side_by_side(measurement, mechanism, uncertainty, calls, warm_up)
            times[n_cases, uncertainty] = cf, ml
            print(
                f"  {n_cases:>10,}  {uncertainty:<12} {cf * 1e3:14.2f} {pw * 1e3:14.2f} {pw / cf:6.2f} "
                f"{ml * 1e3:10.2f} {ml / cf:6.2f}"
            )
            with_it = "with uncertainty" if uncertainty == "first_order" else "no uncertainty"
            aim, met = (f"<= {AIM:g}x", ml / cf <= AIM) if n_cases == 9 else ("", None)
            lines.append(Line(f"identify ML, 7 joints x {n_cases:,} cases, {with_it}", f"{ml * 1e3:.2f} ms",
                              f"closed form {cf * 1e3:.2f} ms", f"{ml / cf:.2f}x", aim, met))  # fmt: skip
    span = f"{sweep[0]:,} to {sweep[-1]:,}" if sweep else ""
    for uncertainty in ("first_order", "none") if len(sweep) > 1 and set(GROWTH) <= set(sweep) else ():
        k_cf, k_ml = (exponent(sweep, [times[n, uncertainty][i] for n in sweep]) for i in (0, 1))
        small, large = (times[n, uncertainty][1] / times[n, uncertainty][0] for n in GROWTH)
        growth = large / small
        print(
            f"  {uncertainty}: time ~ load cases^k from {span}: ML k = {k_ml:.2f}, closed form "
            f"k = {k_cf:.2f}; ratio at {GROWTH[1]:,} over the ratio at {GROWTH[0]:,}: {growth:.2f} (1: as "
            "linear as the closed form)"
        )
        with_it = "with uncertainty" if uncertainty == "first_order" else "no uncertainty"
        lines.append(Line(f"identify ML, 7 joints x {span} cases, {with_it}", f"exponent {k_ml:.2f}",
                          f"closed form exponent {k_cf:.2f}", "", f"<= {EXPONENT_AIM:g}",
                          k_ml <= EXPONENT_AIM))  # fmt: skip
        name = f"identify ML / closed form, {GROWTH[1]:,} over {GROWTH[0]:,} cases, {with_it}"
        against = f"{large:.2f}x over {small:.2f}x"
        lines.append(Line(name, f"{growth:.2f}", against, "", "<= 1", growth <= 1.0))
    print()
    return lines


def profile(top: int = 15) -> None:
    """The likelihood's functions by cumulative time under cProfile, at 9 and at 2000 load cases."""
    for n_cases, calls in ((9, 20), (2000, 2)):
        measurement, mechanism = corner(n_cases)

        def function(measurement=measurement, mechanism=mechanism):
            return hp.identify(measurement, mechanism, estimator=ML)

        function()  # warm-up
        profiler = cProfile.Profile()
        profiler.enable()
        for _ in range(calls):
            function()
        profiler.disable()
        stats = pstats.Stats(profiler).stats  # type: ignore[attr-defined]
        total = max(entry[3] for entry in stats.values())  # (calls, primitive, own, cumulative, callers)
        rows = sorted(
            ((cumulative, f"{path.rsplit('/', 2)[-1]}:{name}", calls_)
             for (path, _, name), (calls_, _, _, cumulative, _) in stats.items() if "hardpoints" in path),
            reverse=True,
        )  # fmt: skip
        print(f"{calls} x identify(estimator='maximum_likelihood'), {n_cases} cases: {total:.3f} s, cProfile")
        for cumulative, where, n in rows[:top]:
            print(f"  {cumulative:8.3f} s {cumulative / total:6.1%}  {n:>6} calls  {where}")
        print()


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=20, help="timed triples of calls per figure (median)")
    parser.add_argument(
        "--quick", action="store_true", help="up to 2000 load cases, one timed triple from 1000 on"
    )
    parser.add_argument("--profile", action="store_true", help="also where the time goes (cProfile)")
    parser.add_argument("--sizes", help="only these load cases, e.g. 9,1000")
    args = parser.parse_args(argv)
    sizes = None if args.sizes is None else tuple(int(n) for n in args.sizes.split(","))
    print(f"machine: {machine()}\n")
    if args.profile:
        profile()
    print_table(run(args.repeat, args.quick, sizes))


if __name__ == "__main__":
    main()
