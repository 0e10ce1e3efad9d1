"""The README's commands and code run as written."""

import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from figures import assert_figures_agree, count_tolerance, figures_agree, find_quoted, numbers, words

from hardpoints.likelihood._solver import CONVERGENCE

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _blocks(language):
    return re.findall(rf"```{language}\n(.*?)```", README, flags=re.S)


def _commands():
    return [line[2:] for block in _blocks("console") for line in block.splitlines() if line.startswith("$ ")]


def test_ci_runs_the_readmes_test_command():
    test_command = next(c for c in _commands() if "pytest" in c)
    ci = (ROOT / ".ci" / "run").read_text()
    assert test_command in ci.splitlines()


#: The README's benchmark command: it reads nothing the other commands write, so it runs in a test
#: of its own (beside the others, on another core).
BENCHMARK = "python benchmarks/run.py"


def _run_readme_step(step, cwd):
    """Run one ``hardpoints ...`` or ``python ...`` step of a README command in ``cwd``; its output."""
    words = shlex.split(step)
    if words[0] == "hardpoints":
        words = [sys.executable, "-m", "hardpoints", *words[1:]]
    elif words[0] == "python":
        words = [sys.executable, *words[1:]]
        if words[1] == "benchmarks/run.py":
            words.append("--repeat=1")  # it runs, as written; one timed call per figure is enough
    out = subprocess.run(words, cwd=cwd, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, (step, out.stderr)
    assert "Traceback" not in out.stderr
    return out


def _copy_of_the_repository(tmp_path):
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    shutil.copytree(ROOT / "benchmarks", tmp_path / "benchmarks")
    return tmp_path


def test_readme_commands_run_in_order(tmp_path):
    # Run each `hardpoints ...` or `python ...` step (the pip install steps are CI's job), in the
    # README's order, in a copy of the repository's examples: later commands read what earlier
    # ones wrote, as they would for a reader typing them. The benchmarks come last and read none of
    # it: test_the_readmes_benchmark_command_runs runs them.
    _copy_of_the_repository(tmp_path)
    commands = [c for c in _commands() if "pytest" not in c]
    assert any(c.endswith("hardpoints demo") for c in commands)
    last_only = commands[-1].startswith(BENCHMARK) and not any(c.startswith(BENCHMARK) for c in commands[:-1])
    assert last_only, "the benchmarks are the README's last command (their own test runs them)"
    printed = {}
    for command in commands[:-1]:
        for step in command.split("&&"):
            if shlex.split(step)[0] == "pip":
                continue
            out = _run_readme_step(step, tmp_path)
            printed[command] = out.stdout.splitlines() + out.stderr.splitlines()
    # the fit's output, as the README shows it: every line shown is printed, in this order
    fit = printed[next(c for c in commands if c.startswith("hardpoints fit "))]
    shown = _block_after("prints (abridged to four of the 25 parameters")
    rows = [line for line in shown if " -> " in line]
    assert len(rows) == 4
    for line in rows:
        assert any(_fit_rows_agree(line, p) for p in fit if " -> " in p), f"not printed: {line!r}"
    assert_in_order([line for line in shown if line not in rows], fit, rtol=FIT_RTOL)


def test_the_readmes_benchmark_command_runs(tmp_path):
    # The README's last command, as written (one timed call per figure), in a copy of the
    # repository. docs/performance.md shows a full run of the benchmarks as they are now: every
    # figure the quick run prints is in its table (the sizes aside: the quick run stops at smaller
    # ones).
    _copy_of_the_repository(tmp_path)
    (command,) = [c for c in _commands() if c.startswith(BENCHMARK)]
    assert "&&" not in command
    benchmark_output = _run_readme_step(command, tmp_path).stdout
    shown = _benchmark_names((ROOT / "docs" / "performance.md").read_text(encoding="utf-8"))
    assert benchmark_output and shown
    assert _benchmark_names(benchmark_output) <= shown


#: A fitted value may be quoted this share of its 1-sigma from what the fit stops at now, its 1-sigma
#: FIT_SIGMA_RTOL relative: the fit stops within its cost tolerance, and along a weakly seen
#: stiffness (37% sigma) the stopping point moves by ~3e-4 sigma when the last bits of its start do
#: (the load cases' order of computation changed them: 6027.1 -> 6026.6 N/mm, 1997.3 -> 1997.0).
FIT_SIGMA_SHARE = 0.01
FIT_SIGMA_RTOL = 1e-3


def _fit_rows_agree(shown: str, printed: str) -> bool:
    """A parameter row of the fit (``name start -> fitted sigma unit determined``) as printed: the
    same words and start, the fitted value within FIT_SIGMA_SHARE of its sigma, the sigma within
    FIT_SIGMA_RTOL."""
    if words(shown) != words(printed):
        return False
    (value, h1), (sigma, h2) = numbers(shown)[-2:]
    (fitted, k1), (sigma_now, k2) = numbers(printed)[-2:]
    return (
        figures_agree(shown.split("->")[0], printed.split("->")[0], rtol=FIT_RTOL)
        and abs(value - fitted) <= h1 + k1 + FIT_SIGMA_SHARE * sigma_now
        and abs(sigma - sigma_now) <= h2 + k2 + FIT_SIGMA_RTOL * sigma_now
    )


#: Relative tolerance on the figures of a fit or an identification (the solvers stop within their
#: tolerances; between BLAS kernels the figures quoted differ by 3e-5 relative at most).
FIT_RTOL = 1e-4

#: Errors below this (mm, or degree) are rounding: "exact" in the noise-free demo.
ROUNDING_MM = 1e-9


def assert_in_order(shown, printed, *, rtol, atol=0.0):
    """Every line of ``shown`` is a line of ``printed`` (figures within the tolerance), in this order."""
    positions = []
    for line in shown:
        found = [k for k, p in enumerate(printed) if figures_agree(line, p, rtol=rtol, atol=atol)]
        assert found, f"not printed: {line!r}"
        positions.append(found[0])
    assert positions == sorted(positions)


def _benchmark_names(text):
    """The names of the final table of ``benchmarks/run.py`` in ``text``, numbers replaced by N."""
    table = text[text.rindex("\nbenchmark ") : text.rindex("\nall benchmarks:")].splitlines()[3:]
    return {re.sub(r"\d[\d,.]*", "N", re.split(r"\s{2,}", row.strip())[0]) for row in table if row.strip()}


@pytest.mark.parametrize("code", _blocks("python"))
def test_readme_python_runs(code, monkeypatch):
    monkeypatch.chdir(ROOT)
    exec(compile(code, "README.md", "exec"), {})


# ---------------------------------------------------------------------------------- figures
# Every figure the README (and docs/design.md) quotes is what the code prints now.
def _block_after(marker):
    """The ```text block that follows ``marker`` in the README, as lines."""
    start = README.index(marker)
    return re.search(r"```text\n(.*?)```", README[start:], flags=re.S).group(1).splitlines()


def _load_example(name):
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_readme_demo_table_is_what_the_demo_prints(tmp_path):
    from hardpoints.demo import run_demo

    # The noise-free errors are rounding (1e-13 to 1e-11 mm, different on every machine): ROUNDING_MM.
    printed = run_demo().to_text().splitlines()
    shown = _block_after("`hardpoints demo` prints")
    assert_figures_agree(shown, printed, rtol=FIT_RTOL, atol=ROUNDING_MM)


def test_the_readme_worked_example_is_what_identify_prints(cli, tmp_path):
    command = next(c for c in _commands() if "examples/pseudo_mcpherson/marks.csv" in c and "--csv" in c)
    words = shlex.split(command)[1:]
    words[words.index("--output") + 1] = tmp_path / "result.json"
    words[words.index("--csv") + 1] = tmp_path / "joints.csv"
    out = cli(*words, cwd=ROOT)
    assert out.code == 0, out.stderr
    printed = out.stdout.splitlines() + out.stderr.splitlines()
    shown = _block_after("prints (abridged to three of the seven joints")
    assert_in_order(shown, printed, rtol=FIT_RTOL)


def test_the_readme_errors_of_the_worked_example_are_what_the_script_prints():
    example = _load_example("example_errors")
    find_quoted(example.summary(example.errors()), README, rtol=FIT_RTOL)


def test_the_screening_rates_quoted_are_what_the_script_prints():
    # Counts of 300 seeded data sets: one that falls within rounding of the test's threshold may fall
    # on the other side on another machine, so each count is compared within count_tolerance.
    example = _load_example("screening_rates")
    found = example.rates(300, 2026)
    counts = {
        "1 to 2 mm": found["1 to 2 mm"],
        "0.4 mm": found["0.4 mm"],
        "false alarms": 300 - found["clean"],
    }
    shown = _block_after("python examples/screening_rates.py")
    pattern = [
        r"  a mark displaced by 1 to 2 mm: named in (\d+) of 300",
        r"  a mark displaced by 0.4 mm: named in (\d+) of 300",
        r"  clean data: a false alarm in (\d+) of 300",
    ]
    readme = [int(re.fullmatch(p, line).group(1)) for p, line in zip(pattern, shown[1:], strict=True)]
    design = " ".join((ROOT / "docs" / "design.md").read_text(encoding="utf-8").split())
    sentence = re.search(
        r"a mark displaced by 1 to 2 mm is named in (\d+) of 300 data sets, one displaced by 0.4 mm in "
        r"(\d+) of 300, and clean data raise a false alarm in (\d+) of 300",
        design,
    )
    assert sentence, "docs/design.md no longer quotes the screening rates"
    for quoted in (readme, [int(g) for g in sentence.groups()]):
        for (what, count), q in zip(counts.items(), quoted, strict=True):
            assert abs(q - count) <= count_tolerance(count, 300), (what, q, count)


def test_the_readme_gives_the_solvers_grid_as_the_code_has_it():
    from hardpoints.joints.line import GRID_DIRECTIONS

    assert f"a grid of {GRID_DIRECTIONS} directions" in " ".join(README.split())


def test_the_readme_json_sample_has_the_keys_of_a_real_result(tmp_path):
    # The sample is abridged ("..." stands for what is left out) but its keys are those of the file.
    import json

    sample = json.loads(_blocks("json")[0])
    real = json.loads(hp_result_json(tmp_path))
    assert sample.keys() == real.keys()
    assert sample["parts"][0].keys() == real["parts"][0].keys()
    assert sample["joints"][0].keys() == real["joints"][0].keys()
    assert sample["joints"][0]["uncertainty"].keys() == real["joints"][0]["uncertainty"].keys()
    assert sample["schema"] == real["schema"] and sample["noise_source"] == real["noise_source"]
    for value, quoted in zip(real["joints"][0]["location"], sample["joints"][0]["location"], strict=True):
        assert abs(value - quoted) <= 5e-4 + FIT_RTOL * abs(value)  # printed to 3 decimals


def hp_result_json(tmp_path):
    import hardpoints as hp

    example = ROOT / "examples" / "pseudo_mcpherson"
    result = hp.identify(
        hp.read_measurement(example / "marks.csv"), hp.read_mechanism(example / "mechanism.toml")
    )
    hp.write_result_json(result, tmp_path / "r.json")
    return (tmp_path / "r.json").read_text()


def test_the_profile_script_accounts_for_identify(tmp_path):
    # benchmarks/profile_identify.py gives docs/performance.md its shares of time: its five top-level
    # stages are disjoint, so their shares add up to at most 100% (plus the rounding of five shares
    # printed to 0.1%), whatever the machine or its load. How much of identify they cover is a
    # measurement of the moment, not checked here.
    out = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "profile_identify.py"), "--cases", "2000"],
        capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    blocks = [b for b in out.stdout.split("\n\n") if "per call under the profiler" in b]
    assert len(blocks) == 2
    for block in blocks:
        stages = [line for line in block.splitlines()[1:] if not line.startswith("    ")]  # no sub-steps
        shares = [float(line.split()[-2]) for line in stages]
        assert len(shares) == 5
        assert all(share >= 0.0 for share in shares) and sum(shares) <= 100.0 + 5 * 0.05, block


def test_the_tracking_sweep_quoted_in_docs_c3d_is_what_the_script_prints():
    # docs/c3d.md, "Long sweeps at tracking noise": the coverage table, its errors within FIT_RTOL
    # and its counts of 10 seeds within count_tolerance; the timing line in its form (a time
    # varies from run to run).
    docs = (ROOT / "docs" / "c3d.md").read_text(encoding="utf-8")
    start = docs.index("python examples/tracking_sweep.py")
    shown = re.search(r"```text\n(.*?)```", docs[start:], flags=re.S).group(1).splitlines()
    run = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "tracking_sweep.py")],
        capture_output=True,
        text=True,
        check=True,
    )
    printed = run.stdout.splitlines()
    assert shown[1:3] == printed[1:3]  # the headings
    assert len(shown) == len(printed)
    for a, b in zip(shown[3:], printed[3:], strict=True):
        *errors_a, within_a, flagged_a = _sweep_row(a)
        *errors_b, within_b, flagged_b = _sweep_row(b)
        assert figures_agree(" ".join(errors_a), " ".join(errors_b), rtol=FIT_RTOL), (a, b)
        for x, y in ((within_a, within_b), (flagged_a, flagged_b)):
            assert abs(x - y) <= count_tolerance(y, 10), (a, b)
    timing = r"10000 frames, 7 joints, 0.2 mm noise: identify with the first-order uncertainty in \d+\.\d\d s"
    assert re.fullmatch(timing, shown[0]) and re.fullmatch(timing, printed[0])


def _sweep_row(line):
    """A row of the tracking-sweep table: ``[name, 3 errors as text..., within (of 10), flagged (of 10)]``."""
    match = re.fullmatch(r"(\S+)((?:\s+[\d.]+){3})\s+(\d+)%\s+(\d+) of 10", line)
    assert match, line
    name, errors, within, flagged = match.groups()
    return [name, *errors.split(), int(within) / 10, int(flagged)]


# ---------------------------------------------------------------------------------- the comparison
def test_figures_agree_through_rounding_but_not_beyond_the_tolerance():
    # 58.736 on one machine is 58.735 on another: the same figure at FIT_RTOL; 58.75 is not.
    assert figures_agree("radial 1241.3 58.736 N/mm", "radial 1241.3 58.735 N/mm", rtol=FIT_RTOL)
    assert not figures_agree("radial 1241.3 58.736 N/mm", "radial 1241.3 58.75 N/mm", rtol=FIT_RTOL)
    assert not figures_agree("radial 1241.3 58.736 N/mm", "axial 1241.3 58.736 N/mm", rtol=FIT_RTOL)
    assert figures_agree("error 3.7e-13 (7.15e-06)", "error 2.1e-11 (7.15e-06)", rtol=0, atol=ROUNDING_MM)
    assert not figures_agree("error 3.7e-13 (7.15e-06)", "error 3.7e-13 (7.35e-06)", rtol=0, atol=ROUNDING_MM)
    # a share of 30 draws: within its binomial sampling error (about 2 draws at 90%), not beyond
    assert figures_agree("within 93%", "within 90%", rtol=0, percent_of=30)
    assert not figures_agree("within 93%", "within 80%", rtol=0, percent_of=30)
    assert count_tolerance(286, 300) > 1 and count_tolerance(300, 300) == 1


def test_find_quoted_finds_the_passage_across_line_breaks_and_refuses_another_figure():
    document = "Over 120 draws the truth lies within the bound in: bushing B 93%\n(at worst 89%), strut 4.1."
    printed = "bushing B 93% (at worst 89%), strut 4.1"
    assert find_quoted(printed, document, rtol=1e-4, percent_of=30) == printed
    with pytest.raises(AssertionError, match="not quoted"):
        find_quoted("bushing B 93% (at worst 89%), strut 4.3", document, rtol=1e-4, percent_of=30)


@pytest.mark.parametrize("options", [(), ("--drift-mm", "0.5")], ids=["rigid", "drifting marks"])
def test_the_reference_independence_quoted_is_what_the_script_prints(options):
    # The closed form's moves are solver outputs (FIT_RTOL); the maximum likelihood's are where its
    # iterations stop, each within CONVERGENCE of its sigma from the same minimum, different on every
    # machine: below twice that is all the README claims of them. With the marks drifting against
    # their parts as well (no load case holds the parts' shapes), the same.
    run = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "reference_independence.py"), *options],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    printed = run.stdout.splitlines()
    shown = _block_after(" ".join(("python examples/reference_independence.py", *options)) + "`")
    assert shown[:2] == printed[:2] and len(shown) == len(printed)
    for a, b in zip(shown[2:], printed[2:], strict=True):
        name_a, closed_a, ml_a = _independence_row(a)
        name_b, closed_b, ml_b = _independence_row(b)
        assert name_a == name_b and figures_agree(closed_a, closed_b, rtol=FIT_RTOL), (a, b)
        for sigmas in (ml_a[1], ml_b[1]):
            assert sigmas < 2 * CONVERGENCE, (a, b)


def _independence_row(line):
    """``(joint, the closed form's figures as text, the maximum likelihood's two figures)``."""
    match = re.fullmatch(r"(\S+)\s+(\S+ \(\s*\S+ sigma\))\s+(\S+) \(\s*(\S+) sigma\)", line)
    assert match, line
    name, closed, move, sigmas = match.groups()
    return name, closed, (float(move), float(sigmas))
