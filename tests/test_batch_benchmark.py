"""benchmarks/bench_batch.py runs, and docs/batch.md shows the lines it prints (not its figures)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("distributed", reason="hardpoints batch needs dask: pip install 'hardpoints[batch]'")

ROOT = Path(__file__).resolve().parents[1]


def labels(lines):
    """Each line's words before its first figure, numbers written N: what a line says, not its values."""
    out = []
    for line in lines:
        text = re.split(r"\s{2,}|:", line.strip())[0]
        if text:
            out.append(re.sub(r"\d[\d,.]*", "N", text))
    return out


def test_the_benchmark_runs_and_prints_the_lines_the_docs_show(tmp_path):
    out = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "bench_batch.py"), "--inputs", "20", "--workers", "1"],
        capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert "Traceback" not in out.stderr
    docs = (ROOT / "docs" / "batch.md").read_text(encoding="utf-8")
    start = docs.index("python benchmarks/bench_batch.py`")
    shown = re.search(r"```text\n(.*?)```", docs[start:], flags=re.S).group(1).splitlines()
    assert labels(out.stdout.splitlines()) == labels(shown)
    assert "20 inputs of 9 load cases" in out.stdout


def test_the_figures_the_docs_quote_are_consistent_with_each_other():
    # A benchmark's figures are one run's measurements, which no test can reproduce; what the docs
    # quote of them must at least hold together: each rate is its time's inverse, each ratio and
    # overhead the quotient and difference of the times shown (to their printed precision).
    docs = (ROOT / "docs" / "batch.md").read_text(encoding="utf-8")
    start = docs.index("python benchmarks/bench_batch.py`")
    shown = re.search(r"```text\n(.*?)```", docs[start:], flags=re.S).group(1)
    inputs = int(re.search(r"^(\d+) inputs of", shown, flags=re.M).group(1))
    cells = [re.split(r"\s{2,}", line.strip()) for line in shown.splitlines()]
    rows = {c[0]: [float(x) for x in c[1:]] for c in cells if len(c) == 4 and c[1][0].isdigit()}
    assert len(rows) == 4, rows
    for name, (seconds, rate, ms) in rows.items():
        assert rate == pytest.approx(inputs / seconds, abs=0.05 + 1e-3 * rate), name
        assert ms == pytest.approx(1000 * seconds / inputs, abs=0.005 + 1e-3 * ms), name
    loop = rows["in-process loop (read, identify, JSON)"][0]
    batch = rows["hardpoints batch, 2 workers, all written"][0]
    plain = rows["the loop on 2 plain processes"][0]
    ratio = float(re.search(r"\(([\d.]+)x on 2 workers\)", shown).group(1))
    assert ratio == pytest.approx(loop / batch, abs=0.005 + 0.01)  # from the rounded times
    overhead = float(re.search(r"/ inputs: ([\d.]+) ms\n", shown).group(1))
    assert overhead == pytest.approx((2 * batch - loop) / inputs * 1000, abs=0.02)
    against_plain = float(re.search(r"their wall\)\) / inputs: (-?[\d.]+) ms", shown).group(1))
    assert against_plain == pytest.approx(2 * (batch - plain) / inputs * 1000, abs=0.02)
    cpu = re.search(
        r"loop ([\d.]+) ms, plain processes [\d.]+ ms, batch ([\d.]+) ms "
        r"\(the command's process ([\d.]+) ms, its workers ([\d.]+) ms\)",
        shown,
    )
    loop_cpu, batch_cpu, own, workers = (float(x) for x in cpu.groups())
    assert batch_cpu == pytest.approx(own + workers, abs=0.011)  # the batch's processes, each shown
    cpu_overhead = float(re.search(r"\(batch CPU - loop CPU\) / inputs: (-?[\d.]+) ms", shown).group(1))
    assert cpu_overhead == pytest.approx(batch_cpu - loop_cpu, abs=0.011)
