"""``hardpoints.fit`` on the built-in pseudo-McPherson, in-process, and its equilibrium solves.

    python benchmarks/bench_fit.py [--quick] [--repeat N] [--profile]

The fit frees, as the model's ``[fit]`` table says, 6 hardpoints (18 coordinates) and 7
stiffnesses and rates (25 parameters), starts from the model with every free hardpoint 3 to 8 mm
off and every stiffness 0.6 to 1.5 times off (``perturbed_model``, seed 0; the four starts: seeds
0 to 3), on marks simulated with 0.02 mm noise and body motion at the paper's 9 load cases (fz
1000, 4000, 7000 N x rack -40, 0, 40 mm), and at 25 and 100 (a 5 x 5 and a 10 x 10 grid over the
same ranges) for the growth with the load cases. ``--quick`` (``run.py --quick``, which
``tests/test_readme.py`` runs): the solves and one fit only. Measured in the same run:

- one equilibrium solve per load case (``sim.solve`` of the start model): the anchor is a plain
  loop of ``sim.solve`` over the load cases one at a time, from the design position; then the
  same cases batched, from the design position (``sim.solve`` without ``start``, the only path
  before the fit started its solves at the previous iterate), and batched from the equilibrium of
  a model 0.05-0.2 mm and 1% away (``start=``: what every solve of a fit after its first does);
- one fit, and the four starts one after the other (wall time, and this process's CPU time: on a
  shared machine the others inflate the first);
- BLAS on its default threads against one thread (``threadpoolctl``) around the same call, the
  two taking turns: the fit (which limits BLAS to one thread itself, ``hardpoints._blas``) and
  the batched solve (which does not);
- the time per iteration at 9, 25 and 100 load cases, and its exponent in the load cases.

``--profile``: instead, where one fit's time goes under ``cProfile`` (the share of its stages), at 9
and 100 load cases.

``--starts``: instead, issue 19's starts, one line per start (:func:`starts`): the mcpherson's 25
parameters at 0.025 mm, noise seeds 0 and 1, four starts each with every hardpoint 3-10 mm and every
stiffness 0.5-2x off, against the optimum (the fit started at the truth); and the double wishbone with
every hardpoint free, noise-free, from the design and the same four starts, against the truth.
``--noise-seeds 0 --no-wishbone`` with it: noise seed 0's lines alone (what ``tests/fit/test_docs.py``
runs against docs/fit.md's block).
``--hold-tolerance X`` with it: the directions held at the residual's level are those below ``X`` of
the largest singular value (default ``fit._solve.LEVEL_HOLD_TOLERANCE``; 1 holds every barely seen
hardpoint direction so, as the reverted merge f753653 did, but with the fit's release of such holds).

``--against SRC``: instead, this tree side by side with another tree's ``src`` (``/work/main/src``),
each run in a fresh process with its ``src`` first on ``PYTHONPATH`` (:func:`against`), the two
taking turns: the CPU time (of that process) of one equilibrium solve at 9 load cases from a nearby
equilibrium and from the design position, and of every fit of issue 19's mcpherson starts (noise
seeds 0 and 1, the truth and the four far starts), per start and for the four together, with the
largest difference of a fitted value and of a sigma between the trees, in the sigma (determined
parameters only), and the trial solves with no equilibrium (``failed``) and their CPU time (``in s``).
"""

from __future__ import annotations

import argparse
import copy
import functools
import json
import os
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import numpy as np
from common import Line, machine, print_table, timed
from threadpoolctl import threadpool_limits

from hardpoints import sim
from hardpoints.fit import FitResult, Loads, _solve, fit, free_parameters, perturbed_model
from hardpoints.io.model import model_from_document, read_model

STARTS = (0, 1, 2, 3)
#: The noise seeds of the mcpherson's starts (``--starts``).
NOISE_SEEDS = (0, 1)
T = TypeVar("T")
SIZES = {9: (3, 3), 25: (5, 5), 100: (10, 10)}


def _case(n_cases: int) -> tuple[sim.Model, sim.Simulation, Loads, np.ndarray]:
    """The truth, its simulation at ``n_cases`` load cases, the loads and the inputs grid (L, 2)."""
    truth = read_model("mcpherson")  # its [fit] table frees the 25 parameters
    n_fz, n_rack = SIZES[n_cases]
    simulation = sim.simulate(
        truth,
        fz=np.linspace(1000, 7000, n_fz),
        rack=np.linspace(-40, 40, n_rack),
        body_motion=True,
        noise_mm=0.02,
        seed=0,
    )
    grid = np.column_stack([simulation.inputs[name] for name in truth.inputs])
    return truth, simulation, Loads.from_simulation(simulation), grid


def _turns(first: Callable[[], object], second: Callable[[], object], rounds: int) -> tuple[float, float]:
    """Median wall times (s) of two calls taking turns, ``rounds`` each (no warm-up: both were run)."""
    a: list[float] = []
    b: list[float] = []
    for k in range(rounds):
        for function, out in ((first, a), (second, b)) if k % 2 == 0 else ((second, b), (first, a)):
            start = time.perf_counter()
            function()
            out.append(time.perf_counter() - start)
    return float(np.median(a)), float(np.median(b))


def _wall_and_cpu(function: Callable[[], T], repeat: int, warm_up: bool = True) -> tuple[float, float, T]:
    """Median wall and CPU (this process) times, s, of ``function()`` over ``repeat`` calls, and its value.

    On a machine shared with other jobs the wall time is inflated by the others; the CPU time of a
    call on one BLAS thread is not (the fit limits BLAS to one thread itself).
    """
    value = function() if warm_up else None
    wall, cpu = [], []
    for _ in range(max(1, repeat)):
        start, start_cpu = time.perf_counter(), time.process_time()
        value = function()
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return float(np.median(wall)), float(np.median(cpu)), value  # type: ignore[return-value]


def _one_thread(function: Callable[[], object]) -> Callable[[], object]:
    def limited() -> object:
        with threadpool_limits(limits=1, user_api="blas"):
            return function()

    return limited


def run(repeat: int, quick: bool) -> list[Line]:
    truth, simulation, loads, grid = _case(9)
    start = perturbed_model(truth, 0)
    near = perturbed_model(start, 0, hardpoint_mm=(0.05, 0.2), factor=(0.99, 1.01))
    nearby = sim.solve(near, grid)
    warm = (nearby.R_g_b, nearby.t_g_b, nearby.reactions)
    solve_rounds = max(1, min(repeat, 20))
    L = len(grid)

    def loop() -> None:
        for row in grid:
            sim.solve(start, row[None])

    loop_s = timed(loop, solve_rounds)[0]
    cold_s = timed(lambda: sim.solve(start, grid), solve_rounds)[0]
    warm_s = timed(lambda: sim.solve(start, grid, start=warm), solve_rounds)[0]
    cold_iterations = sim.solve(start, grid).iterations
    warm_iterations = sim.solve(start, grid, start=warm).iterations
    print(f"equilibrium solve, mcpherson start model, {L} load cases (ms per load case):")
    print(f"  loop of sim.solve per case, design start  {loop_s / L * 1e3:8.2f}")
    print(f"  sim.solve batched, design start           {cold_s / L * 1e3:8.2f}   ({cold_iterations} iter.)")
    print(f"  sim.solve batched, start= nearby          {warm_s / L * 1e3:8.2f}   ({warm_iterations} iter.)")
    print(f"  batched / loop: design start {cold_s / loop_s:.2f}x, start= nearby {warm_s / loop_s:.2f}x")
    print()

    fit_rounds = max(1, min(repeat, 3))
    seconds, cpu, result = _wall_and_cpu(
        lambda: fit(simulation.measurement, start, loads), fit_rounds, warm_up=not quick
    )
    n = len(result.parameters)
    solve_line = Line(
        "equilibrium solve per load case (start=)",
        f"{warm_s / L * 1e3:.2f} ms",
        f"per-case loop {loop_s / L * 1e3:.2f} ms",
        f"{warm_s / loop_s:.2f}x",
        "<= 5 ms",
        warm_s / L <= 5e-3,
    )
    fit_line = Line(
        f"fit, mcpherson {n} parameters x {L} cases",
        f"{seconds:.2f} s (CPU {cpu:.2f} s)",
        f"one solve {cold_s * 1e3:.0f} ms",
        f"{seconds / cold_s:.0f}x",
        "<= 5 s",
        seconds <= 5.0,
    )
    print(f"fit, mcpherson, {n} parameters x {L} load cases, 0.02 mm noise:")
    print(f"  fit (seed 0)              {seconds:8.2f} s   ({result.iterations} iterations; CPU {cpu:.2f} s)")
    print(f"  per iteration             {seconds / result.iterations:8.3f} s")
    if quick:  # run.py --quick (the README's command, which a test runs): one fit, nothing more
        print()
        return [solve_line, fit_line]
    starts: list[FitResult] = []

    def four() -> None:
        starts.clear()
        for seed in STARTS:
            starts.append(fit(simulation.measurement, perturbed_model(truth, seed), loads))

    four_s, four_cpu, _ = _wall_and_cpu(four, 1, warm_up=False)
    print(
        f"  four starts (seeds 0-3)   {four_s:8.2f} s   "
        f"({', '.join(str(r.iterations) for r in starts)} iterations; CPU {four_cpu:.2f} s)"
    )
    print()

    rounds = max(1, min(repeat, 3))
    fit_default, fit_single = _turns(
        lambda: fit(simulation.measurement, start, loads),
        _one_thread(lambda: fit(simulation.measurement, start, loads)),
        rounds,
    )
    solve_default, solve_single = _turns(
        lambda: sim.solve(start, grid), _one_thread(lambda: sim.solve(start, grid)), max(1, min(repeat, 10))
    )
    print("BLAS default threads against one thread (default / one):")
    print(
        f"  fit                       {fit_default:8.2f} s  {fit_single:8.2f} s   "
        f"{fit_default / fit_single:.2f}x"
    )
    print(
        f"  sim.solve, {L} cases       {solve_default * 1e3:8.1f} ms {solve_single * 1e3:8.1f} ms  "
        f"{solve_default / solve_single:.2f}x"
    )
    print()

    per_iteration = {L: seconds / result.iterations}
    per_case_solve = {L: cold_s / L}
    for size in (25, 100):
        _, sim_k, loads_k, grid_k = _case(size)
        seconds_k, result_k = timed(
            functools.partial(fit, sim_k.measurement, start, loads_k), 1, warm_up=False
        )
        per_iteration[size] = seconds_k / result_k.iterations
        per_case_solve[size] = (
            timed(functools.partial(sim.solve, start, grid_k), max(1, min(repeat, 5)))[0] / size
        )
        print(
            f"fit at {size} load cases      {seconds_k:8.2f} s   ({result_k.iterations} iterations, "
            f"{per_iteration[size]:.3f} s each); solve {per_case_solve[size] * 1e3:.2f} ms per case"
        )
    sizes = sorted(per_iteration)
    exponent = np.polyfit(np.log(sizes), np.log([per_iteration[s] for s in sizes]), 1)[0]
    print(f"time per iteration against load cases {sizes[0]} to {sizes[-1]}: exponent {exponent:.2f}")
    print()
    return [
        solve_line,
        fit_line,
        Line(
            f"fit, four starts x {L} cases",
            f"{four_s:.2f} s (CPU {four_cpu:.2f} s)",
            "",
            "",
            "<= 5 s (goal 2 s)",
            four_s <= 5.0,
        ),
        Line(
            "fit, BLAS default threads",
            f"{fit_default:.2f} s",
            f"one thread {fit_single:.2f} s",
            f"{fit_default / fit_single:.2f}x",
            "<= 1.10x",
            fit_default / fit_single <= 1.10,
        ),
        Line(
            f"fit per iteration, {sizes[0]} to {sizes[-1]} cases",
            f"exponent {exponent:.2f}",
            f"{per_iteration[sizes[0]]:.3f} to {per_iteration[sizes[-1]]:.3f} s",
            "",
            "<= 1.1 (linear)",
            exponent <= 1.1,
        ),
    ]


#: The stages of a fit ``--profile`` shows: (label, module file ending, function name).
STAGES = (
    ("linearisations (sensitivities)", "fit/_equilibrium.py", "sensitivities"),
    ("  derived models, all (Parameters.apply)", "fit/_parameters.py", "apply"),
    ("  assemblies, all (sim assemble)", "sim/_solver.py", "assemble"),
    ("equilibrium solves (sim.solve)", "sim/_solver.py", "solve"),
    ("  Newton steps (their stiffness the most)", "sim/_solver.py", "_newton_step"),
    ("least squares' null directions", "fit/_solve.py", "null_directions"),
    ("result and covariance", "fit/_fit.py", "_result"),
)


def profile(n_cases: int = 9) -> None:
    """Where one fit's time goes, under cProfile: the share of each of :data:`STAGES` (cumulative)."""
    import cProfile
    import pstats

    truth, simulation, loads, _ = _case(n_cases)
    start = perturbed_model(truth, 0)
    fit(simulation.measurement, start, loads)  # warm-up
    profiler = cProfile.Profile()
    profiler.enable()
    fit(simulation.measurement, start, loads)
    profiler.disable()
    stats = pstats.Stats(profiler).stats  # type: ignore[attr-defined]
    total = max(ct for (_, _, name), (_, _, _, ct, _) in stats.items() if name == "fit")
    print(f"one fit at {n_cases} load cases under cProfile: {total:.2f} s")
    for label, module, function in STAGES:
        seconds = sum(
            ct
            for (path, _, name), (_, _, _, ct, _) in stats.items()
            if name == function and path.endswith(module)
        )
        print(f"  {label:44s} {seconds:7.2f} s  {100 * seconds / total:5.1f} %")
    print()


#: The double wishbone with every hardpoint free but the contact patch, and its spring rate.
WISHBONE_EVERY_HARDPOINT = [
    "lower_front", "lower_rear", "lower_pivot", "lower_ball", "upper_front", "upper_rear", "upper_pivot",
    "upper_ball", "spring_lower", "spring_upper", "tie_rod_outer", "tie_rod_inner", "coil_over.rate",
]  # fmt: skip
#: The mcpherson's parameters shown by value in :func:`starts`: the weakest seen stiffnesses.
SHOWN = ("top_mount.radial", "bushing_A.radial")


def _far_start(model: sim.Model, seed: int) -> sim.Model:
    """A start with every free hardpoint 3-10 mm and every stiffness 0.5-2x off (issue 19)."""
    return perturbed_model(model, seed, hardpoint_mm=(3.0, 10.0), factor=(0.5, 2.0))


def _paper_cases(model: sim.Model, noise_mm: float, seed: int) -> tuple[sim.Simulation, Loads]:
    simulation = sim.simulate(
        model, fz=[1000, 4000, 7000], rack=[-40, 0, 40], body_motion=True, noise_mm=noise_mm, seed=seed
    )
    return simulation, Loads.from_simulation(simulation)


def _timed_fit(
    simulation: sim.Simulation, start: sim.Model, loads: Loads
) -> tuple[float, float, FitResult, str]:
    """Wall and CPU time (s) of one fit, its result, and its holds at the residual's level: the
    iterations with a direction held only at that level and the largest such direction's singular
    value relative to the largest (recorded around ``_solve.null_directions``, which adds one
    singular value decomposition of the reduced Jacobian per iteration, about 1% of the time)."""
    ratios: list[float] = []
    original = _solve.null_directions

    def recording(J_params, J_nuisance, noise_mm=0.0, geometric=None, hold_mm=None):
        keep, null = original(J_params, J_nuisance, noise_mm, geometric, hold_mm)
        by_residual = [w.singular_value for w in null if w.by_residual]
        if by_residual:
            top = np.linalg.svd(_solve.reduced_jacobian(J_params, J_nuisance), compute_uv=False).max()
            ratios.append(max(by_residual) / top)
        return keep, null

    _solve.null_directions = recording
    try:
        wall, cpu, result = _wall_and_cpu(lambda: fit(simulation.measurement, start, loads), 1, warm_up=False)
    finally:
        _solve.null_directions = original
    held = f"{len(ratios)} at {max(ratios):.1g}" if ratios else "none"
    return wall, cpu, result, held


def starts(noise_seeds: tuple[int, ...] = NOISE_SEEDS, with_wishbone: bool = True) -> None:
    """Issue 19's starts, one line each: iterations, wall and CPU time, converged, the residual, the
    holds at the residual's level (:func:`_timed_fit`) and where the fit ends.

    The mcpherson (``noise_seeds``, by default 0 and 1; each seed's lines are the same whichever
    others are run): the largest distance of a determined parameter from the optimum, in its sigma,
    and the weakest seen stiffnesses' values (N/mm) beside the optimum's (the fit started at the
    truth). With ``with_wishbone``, the noise-free double wishbone with every hardpoint free: the
    largest error of a determined coordinate (mm) and of the rate (relative) against the truth.
    """
    truth = read_model("mcpherson")
    names = free_parameters(truth).names
    shown = [names.index(name) for name in SHOWN]
    print(
        f"hardpoint directions seen at second order (below {_solve.LEVEL_HOLD_TOLERANCE:g} of the largest) "
        "held at the residual's level"
    )
    print("mcpherson, 25 parameters x 9 load cases, 0.025 mm, starts 3-10 mm and 0.5-2x off:")
    columns = f"{'iter':>4} {'wall s':>7} {'CPU s':>6} {'converged':>9} {'RMS mm':>8} {'level holds':>11}"
    print(
        f"  {'seed':>4} {'start':>6} {columns} {'determined':>10} {'from optimum':>12}  "
        + "  ".join(f"{name:>16}" for name in SHOWN)
    )
    for noise_seed in noise_seeds:
        simulation, loads = _paper_cases(truth, 0.025, noise_seed)
        optimum = fit(simulation.measurement, truth, loads)
        determined = np.array([p.determined for p in optimum.parameters])
        values = "  ".join(f"{optimum.values[k]:16.1f}" for k in shown)
        print(
            f"  {noise_seed:>4} {'truth':>6} {optimum.iterations:>4} {'':>7} {'':>6} "
            f"{str(optimum.converged):>9} {optimum.rms_mm:8.4f} {'':>11} "
            f"{determined.sum():>7}/{len(names)} {'optimum':>12}  {values}"
        )
        total = 0.0
        for seed in STARTS:
            wall, cpu, result, held = _timed_fit(simulation, _far_start(truth, seed), loads)
            total += cpu
            apart = np.abs(result.values - optimum.values)[determined] / optimum.sigmas[determined]
            values = "  ".join(f"{result.values[k]:16.1f}" for k in shown)
            print(
                f"  {noise_seed:>4} {seed:>6} {result.iterations:>4} {wall:7.2f} {cpu:6.2f} "
                f"{str(result.converged):>9} {result.rms_mm:8.4f} {held:>11} "
                f"{sum(p.determined for p in result.parameters):>7}/{len(names)} "
                f"{apart.max():>12.2g}  {values}"
            )
        print(f"  noise seed {noise_seed}: the four starts {total:.2f} s of CPU")
    if not with_wishbone:
        print()
        return
    document = copy.deepcopy(read_model("double-wishbone").document)
    document["fit"] = {"free": WISHBONE_EVERY_HARDPOINT}
    wishbone = model_from_document(document, "double-wishbone, every hardpoint free")
    true = free_parameters(wishbone).values()
    mm = np.array([p.unit == "mm" for p in free_parameters(wishbone).items])
    simulation, loads = _paper_cases(wishbone, 0.0, 0)
    print()
    print(f"double wishbone, every hardpoint free and the spring rate ({len(true)} parameters), noise-free:")
    print(f"  {'start':>6} {columns} {'determined':>10} {'coordinate mm':>13} {'rate':>8}")
    for label in ("design", *map(str, STARTS)):
        start = wishbone if label == "design" else _far_start(wishbone, int(label))
        wall, cpu, result, held = _timed_fit(simulation, start, loads)
        determined = np.array([p.determined for p in result.parameters])
        error = np.abs(result.values - true)
        rate = (error / np.abs(np.where(mm, 1.0, true)))[determined & ~mm].max(initial=0.0)
        print(
            f"  {label:>6} {result.iterations:>4} {wall:7.2f} {cpu:6.2f} {str(result.converged):>9} "
            f"{result.rms_mm:8.1e} {held:>11} {determined.sum():>7}/{len(true)} "
            f"{error[determined & mm].max():13.1e} {rate:8.1e}"
        )
    print()


def _worker(task: str, noise_seed: int, seed: str) -> dict:
    """One task of :func:`against`, in this process (whatever ``hardpoints`` it imports).

    ``solve``: the CPU time (s, median of 20) of ``sim.solve`` of the perturbed mcpherson at 9 load
    cases, from a nearby model's equilibrium (``start=``, as a fit's trial) and from the design
    position. ``fit``: one fit of :func:`starts`'s mcpherson (``seed``: ``truth`` or a far start),
    its CPU time, iterations, values, sigmas and determined flags, and the trial solves that found
    no equilibrium (``sim.solve`` raising inside the fit's iterations).
    """
    truth = read_model("mcpherson")
    if task == "solve":
        _, _, _, grid = _case(9)
        start = perturbed_model(truth, 0)
        near = perturbed_model(start, 0, hardpoint_mm=(0.05, 0.2), factor=(0.99, 1.01))
        nearby = sim.solve(near, grid)
        warm = (nearby.R_g_b, nearby.t_g_b, nearby.reactions)
        out = {}
        for name, call in (
            ("nearby", lambda: sim.solve(start, grid, start=warm, check=False)),
            ("design", lambda: sim.solve(start, grid)),
        ):
            call()
            cpu = []
            for _ in range(20):
                begin = time.process_time()
                call()
                cpu.append(time.process_time() - begin)
            out[name] = float(np.median(cpu))
        return out
    from hardpoints.fit import _equilibrium

    failed = [0, 0.0]  # solves with no equilibrium, and their CPU time (s)
    original = _equilibrium.solve

    def counted(*args, **kwargs):
        begin = time.process_time()
        try:
            return original(*args, **kwargs)
        except sim.SimulationError:
            failed[0] += 1
            failed[1] += time.process_time() - begin
            raise

    _equilibrium.solve = counted
    rejected: list[str] = []  # each trial with no equilibrium: its largest parameter change
    names = free_parameters(truth).names
    state = _solve.Problem.state

    def traced(problem, u, start=None, **kwargs):
        solved = state(problem, u, start, **kwargs)
        if solved is None and problem._tangent is not None:
            step = np.asarray(u) - problem._tangent[1]
            k = int(np.argmax(np.abs(step)))
            rejected.append(f"{names[k]} {step[k]:+.1f}")
        return solved

    _solve.Problem.state = traced
    simulation, loads = _paper_cases(truth, 0.025, noise_seed)
    model = truth if seed == "truth" else _far_start(truth, int(seed))
    begin = time.process_time()
    result = fit(simulation.measurement, model, loads)
    return {
        "cpu": time.process_time() - begin,
        "iterations": result.iterations,
        "converged": bool(result.converged),
        "rms": result.rms_mm,
        "values": result.values.tolist(),
        "sigmas": result.sigmas.tolist(),
        "determined": [bool(p.determined) for p in result.parameters],
        "failed": failed[0],
        "failed_cpu": failed[1],
        "rejected": rejected,
    }


#: Processes of each tree :func:`against` times the solves in (their least median is shown).
SOLVE_ROUNDS = 3


def _in_tree(src: str, task: str, noise_seed: int = 0, seed: str = "truth") -> dict:
    """:func:`_worker` in a fresh process with ``src`` first on ``PYTHONPATH``."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([src, *[p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]])
    command = [sys.executable, __file__, "--worker", task, str(noise_seed), seed]
    done = subprocess.run(command, env=env, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def against(other: str) -> None:
    """This tree and ``other`` (a ``src`` folder) side by side: the solves, then every start's fit.

    The two trees take turns (this one first on even turns), so that both see the same load of a
    shared machine; the ratios are this tree's CPU time over the other's.
    """
    ours = str(Path(__file__).resolve().parents[1] / "src")
    print(f"this tree: {ours}\nagainst:   {other}\n")
    rejected: list[str] = []

    def both(task: str, noise_seed: int = 0, seed: str = "truth", turn: int = 0) -> tuple[dict, dict]:
        order = (ours, other) if turn % 2 == 0 else (other, ours)
        got = {src: _in_tree(src, task, noise_seed, seed) for src in order}
        return got[ours], got[other]

    rounds = [both("solve", turn=k) for k in range(SOLVE_ROUNDS)]
    a, b = ({name: min(r[side][name] for r in rounds) for name in rounds[0][0]} for side in (0, 1))
    print(
        f"one equilibrium solve, mcpherson start model, 9 load cases (ms of CPU, the least of {SOLVE_ROUNDS} "
        "processes' medians of 20, the trees taking turns):"
    )
    print(f"  {'':24} {'this':>8} {'other':>8} {'ratio':>6}")
    for name, label in (("nearby", "start= nearby (a trial)"), ("design", "design position")):
        print(f"  {label:24} {a[name] * 1e3:8.2f} {b[name] * 1e3:8.2f} {a[name] / b[name]:6.2f}")
    print()
    print("mcpherson, 25 parameters x 9 load cases, 0.025 mm, starts 3-10 mm and 0.5-2x off (CPU s):")
    print(
        f"  {'seed':>4} {'start':>5} {'iter':>9} {'failed':>7} {'in s':>11} "
        f"{'this':>6} {'other':>6} {'ratio':>6} {'RMS mm':>7} {'values':>8} {'sigmas':>8}"
        "   (largest differences, in sigma)"
    )
    turn = 0
    for noise_seed in (0, 1):
        total = np.zeros(2)
        for seed in ("truth", *map(str, STARTS)):
            a, b = both("fit", noise_seed, seed, turn)
            turn += 1
            determined = np.array(a["determined"]) & np.array(b["determined"])
            sigma = np.array(a["sigmas"])[determined]
            values = np.abs(np.subtract(a["values"], b["values"]))[determined] / sigma
            sigmas = np.abs(np.subtract(a["sigmas"], b["sigmas"]))[determined] / sigma
            if seed != "truth":
                total += (a["cpu"], b["cpu"])
            for tree, got in (("this", a), ("other", b)):
                if got["rejected"]:
                    rejected.append(f"  {noise_seed:>4} {seed:>5} {tree:>5}  " + ", ".join(got["rejected"]))
            print(
                f"  {noise_seed:>4} {seed:>5} {a['iterations']:>4}/{b['iterations']:<4} "
                f"{a['failed']:>3}/{b['failed']:<3} {a['failed_cpu']:5.2f}/{b['failed_cpu']:<5.2f} "
                f"{a['cpu']:6.2f} {b['cpu']:6.2f} "
                f"{a['cpu'] / b['cpu']:6.2f} "
                f"{a['rms']:7.4f} {values.max():8.1e} {sigmas.max():8.1e}"
                + ("" if a["converged"] and b["converged"] else "   not converged")
            )
        print(
            f"  noise seed {noise_seed}, the four starts: {total[0]:.2f} s of CPU against {total[1]:.2f} s, "
            f"{total[0] / total[1]:.2f}x"
        )
    print()
    if rejected:
        print("trials with no equilibrium: the largest change of an internal parameter (a logarithm for")
        print("a stiffness or a rate, mm for a coordinate), one per trial:")
        print("\n".join(rejected))
        print()


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the solves and one fit only (no warm-up)")
    parser.add_argument(
        "--repeat", type=int, default=3, help="timed calls per figure (median; at most 3 fits)"
    )
    parser.add_argument(
        "--profile", action="store_true", help="only where one fit's time goes (cProfile), at 9 and 100 cases"
    )
    parser.add_argument(
        "--starts",
        action="store_true",
        help="only issue 19's starts: mcpherson and double wishbone, per start",
    )
    parser.add_argument(
        "--noise-seeds",
        type=int,
        nargs="+",
        default=list(NOISE_SEEDS),
        help="with --starts: the mcpherson's noise seeds (default 0 1)",
    )
    parser.add_argument(
        "--wishbone",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="with --starts: the double wishbone's starts too (--no-wishbone: the mcpherson's only)",
    )
    parser.add_argument(
        "--hold-tolerance",
        type=float,
        default=None,
        help="with --starts: hold at the residual's level the hardpoint directions below this singular "
        "value relative to the largest (fit._solve.LEVEL_HOLD_TOLERANCE; 1: every barely seen one, "
        "as the reverted merge f753653 did)",
    )
    parser.add_argument(
        "--against",
        metavar="SRC",
        help="only this tree's solves and issue 19's mcpherson starts side by side with another tree's "
        "src (e.g. /work/main/src), each in its own process",
    )
    parser.add_argument("--worker", nargs=3, help=argparse.SUPPRESS)  # one task of --against
    args = parser.parse_args(argv)
    if args.worker:
        print(json.dumps(_worker(args.worker[0], int(args.worker[1]), args.worker[2])))
        return
    if args.hold_tolerance is not None:
        _solve.LEVEL_HOLD_TOLERANCE = args.hold_tolerance
    print(f"machine: {machine()}\n")
    if args.against:
        against(args.against)
        return
    if args.starts:
        starts(tuple(args.noise_seeds), args.wishbone)
        return
    if args.profile:
        profile(9)
        profile(100)
        return
    print_table(run(args.repeat, args.quick))


if __name__ == "__main__":
    main()
