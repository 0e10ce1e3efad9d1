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
