"""The README's commands and code run as written."""

import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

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


def test_readme_commands_run_in_order(tmp_path):
    # Run each `hardpoints ...` or `python ...` step (the pip install steps are CI's job), in the
    # README's order, in a copy of the repository's examples: later commands read what earlier
    # ones wrote, as they would for a reader typing them.
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    shutil.copytree(ROOT / "benchmarks", tmp_path / "benchmarks")
    commands = [c for c in _commands() if "pytest" not in c]
    assert any(c.endswith("hardpoints demo") for c in commands)
    benchmark_output = None
    printed = {}
    for command in commands:
        for step in command.split("&&"):
            words = shlex.split(step)
            if words[0] == "pip":
                continue
            if words[0] == "hardpoints":
                words = [sys.executable, "-m", "hardpoints", *words[1:]]
            elif words[0] == "python":
                words = [sys.executable, *words[1:]]
                if words[1] == "benchmarks/run.py":
                    words.append("--repeat=1")  # it runs, as written; one timed call per figure is enough
            out = subprocess.run(words, cwd=tmp_path, capture_output=True, text=True, timeout=300)
            assert out.returncode == 0, (command, out.stderr)
            assert "Traceback" not in out.stderr
            printed[command] = out.stdout.splitlines() + out.stderr.splitlines()
            if words[1:2] == ["benchmarks/run.py"]:
                benchmark_output = out.stdout
    # the fit's output, as the README shows it: every line shown is printed, in this order
    fit = printed[next(c for c in commands if c.startswith("hardpoints fit "))]
    positions = [fit.index(line) for line in _block_after("prints (abridged to three of the 25 parameters")]
    assert positions == sorted(positions)
    # docs/performance.md shows a full run of the benchmarks as they are now: every figure the
    # quick run prints is in its table (the sizes aside: the quick run stops at smaller ones).
    shown = _benchmark_names((ROOT / "docs" / "performance.md").read_text(encoding="utf-8"))
    assert benchmark_output is not None and shown
    assert _benchmark_names(benchmark_output) <= shown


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


def _same_figures(shown, printed):
    """Two table lines are the same, but for rounding noise: errors below 1e-6 mm (or degree)
    printed as exponents (8.4e-13), or as 0 for axes equal to the last bit, may differ between
    machines."""
    a, b = shown.split(), printed.split()
    if len(a) != len(b):
        return False
    tiny = r"0|\d\.\de-\d\d"
    for x, y in zip(a, b):
        if x != y and not (re.fullmatch(tiny, x) and re.fullmatch(tiny, y)):
            return False
        if x != y and not (float(x) < 1e-6 and float(y) < 1e-6):
            return False
    return True


def test_the_readme_demo_table_is_what_the_demo_prints(tmp_path):
    from hardpoints.demo import run_demo

    printed = run_demo().to_text().splitlines()
    shown = _block_after("`hardpoints demo` prints")
    assert len(shown) == len(printed)
    for a, b in zip(shown, printed):
        assert _same_figures(a, b), (a, b)


def test_the_readme_worked_example_is_what_identify_prints(cli, tmp_path):
    command = next(c for c in _commands() if "examples/pseudo_mcpherson/marks.csv" in c and "--csv" in c)
    words = shlex.split(command)[1:]
    words[words.index("--output") + 1] = tmp_path / "result.json"
    words[words.index("--csv") + 1] = tmp_path / "joints.csv"
    out = cli(*words, cwd=ROOT)
    assert out.code == 0, out.stderr
    printed = out.stdout.splitlines() + out.stderr.splitlines()
    shown = _block_after("prints (abridged to three of the seven joints")
    positions = [printed.index(line) for line in shown]  # every line shown is printed, in this order
    assert positions == sorted(positions)


def test_the_readme_errors_of_the_worked_example_are_what_the_script_prints():
    example = _load_example("example_errors")
    assert example.summary(example.errors()) in " ".join(README.split())


def test_the_screening_rates_quoted_are_what_the_script_prints():
    example = _load_example("screening_rates")
    found = example.rates(300, 2026)
    shown = _block_after("python examples/screening_rates.py")
    assert shown[1:] == [
        f"  a mark displaced by 1 to 2 mm: named in {found['1 to 2 mm']} of 300",
        f"  a mark displaced by 0.4 mm: named in {found['0.4 mm']} of 300",
        f"  clean data: a false alarm in {300 - found['clean']} of 300",
    ]
    design = " ".join((ROOT / "docs" / "design.md").read_text(encoding="utf-8").split())
    false_alarms = 300 - found["clean"]
    assert (
        f"a mark displaced by 1 to 2 mm is named in {found['1 to 2 mm']} of 300 data sets, one displaced by "
        f"0.4 mm in {found['0.4 mm']} of 300, and clean data raise a false alarm in {false_alarms} of 300"
    ) in design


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
    assert [round(v, 3) for v in real["joints"][0]["location"]] == sample["joints"][0]["location"]


def hp_result_json(tmp_path):
    import hardpoints as hp

    example = ROOT / "examples" / "pseudo_mcpherson"
    result = hp.identify(
        hp.read_measurement(example / "marks.csv"), hp.read_mechanism(example / "mechanism.toml")
    )
    hp.write_result_json(result, tmp_path / "r.json")
    return (tmp_path / "r.json").read_text()


def test_the_profile_script_accounts_for_identify(tmp_path):
    # benchmarks/profile_identify.py gives docs/performance.md its shares of time: its top-level
    # stages are disjoint and cover identify (what they leave out is bookkeeping).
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
        assert 80.0 <= sum(shares) <= 100.5, block


def test_the_tracking_sweep_quoted_in_docs_c3d_is_what_the_script_prints():
    # docs/c3d.md, "Long sweeps at tracking noise": the coverage table exactly; the timing line in
    # its form (a time varies from run to run).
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
    assert shown[1:] == printed[1:]
    timing = r"10000 frames, 7 joints, 0.2 mm noise: identify with the first-order uncertainty in \d+\.\d\d s"
    assert re.fullmatch(timing, shown[0]) and re.fullmatch(timing, printed[0])
