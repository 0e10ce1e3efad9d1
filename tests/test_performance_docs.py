"""docs/performance.md's figures of the CSV reader, of BLAS's threads and of the plain pipeline hold
together.

They are one run's measurements, which no test can reproduce; what the page shows of them must at
least be consistent: each ratio the quotient of the times (or peaks) shown beside it, each rate the
size over the time, each row of the final table the figures of its section, to their printed
precision.
"""

import re
from pathlib import Path

import pytest

DOCS = (Path(__file__).resolve().parents[1] / "docs" / "performance.md").read_text(encoding="utf-8")


def _half(token: str) -> float:
    return 0.5 * 10.0 ** -len(token.partition(".")[2])


def _quotient_agrees(shown: str, numerator: str, denominator: str) -> bool:
    """``shown`` (printed) is ``numerator / denominator`` (printed) within the rounding of all three."""
    a, b = float(numerator), float(denominator)
    low = (a - _half(numerator)) / (b + _half(denominator))
    high = (a + _half(numerator)) / (b - _half(denominator))
    return low - _half(shown) <= float(shown) <= high + _half(shown)


def _section(first: str) -> list[str]:
    start = DOCS.index(first)
    return DOCS[start : DOCS.index("\n\n", start)].splitlines()


CSV_ROW = re.compile(
    r"^\s*([\d.]+)M\s+([\d,]+) (hardpoints|numpy\.loadtxt|numpy\.loadtxt, 6 columns|csv loop)\s+"
    r"([\d.]+)\s+(\d+)\s+(\d+)\s+(\d+)$"
)
CSV_SUMMARY = re.compile(
    r"^\s+([\d,]+) load cases; hardpoints / numpy\.loadtxt: time ([\d.]+)x, peak memory ([\d.]+)x"
)


def _csv_sizes() -> list[tuple[str, dict[str, tuple[str, ...]], tuple[str, str]]]:
    sizes, readers = [], {}
    for line in _section("csv: read_measurement_csv against numpy.loadtxt"):
        if row := CSV_ROW.match(line):
            readers[row.group(3)] = row.groups()
        elif summary := CSV_SUMMARY.match(line):
            sizes.append((summary.group(1), readers, (summary.group(2), summary.group(3))))
            readers = {}
    return sizes


def test_the_csv_ratios_are_the_quotients_of_the_figures_shown():
    sizes = _csv_sizes()
    assert [n for n, _, _ in sizes] == ["1,000", "100,000"]
    for _, readers, (time_ratio, memory_ratio) in sizes:
        assert set(readers) == {"hardpoints", "numpy.loadtxt", "numpy.loadtxt, 6 columns", "csv loop"}
        ours, anchor = readers["hardpoints"], readers["numpy.loadtxt"]
        assert _quotient_agrees(time_ratio, ours[3], anchor[3])
        assert _quotient_agrees(memory_ratio, ours[5], anchor[5])
        for size_mb, _, _, seconds, rate, peak, over in readers.values():
            assert _quotient_agrees(rate, size_mb, seconds)
            assert int(over) <= int(peak)


@pytest.mark.parametrize("size", [0, 1])
def test_the_csv_rows_of_the_table_are_the_sections_figures(size):
    n_cases, readers, (time_ratio, memory_ratio) = _csv_sizes()[size]
    ours, anchor = readers["hardpoints"], readers["numpy.loadtxt"]
    row = next(line for line in DOCS.splitlines() if line.startswith(f"read CSV {n_cases} load cases"))
    assert f"({ours[0]} MB)" in row
    assert f"{ours[3]} s, {ours[5]} MB" in row and f"numpy.loadtxt {anchor[3]} s, {anchor[5]} MB" in row
    assert f"{time_ratio}x, {memory_ratio}x" in row


THREAD_ROW = re.compile(r"^\s*([\d,]+)\s+(\d+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)-([\d.]+)\s*$")


def test_the_thread_ratios_are_the_quotients_of_the_times_shown():
    rows = [m.groups() for line in _section("BLAS threads: identify") if (m := THREAD_ROW.match(line))]
    assert [r[0] for r in rows] == ["9", "2,000", "100,000"]
    for n_cases, _, default, single, ratio, low, high in rows:
        assert _quotient_agrees(ratio, default, single)
        assert float(low) <= float(high)
        row = next(l for l in DOCS.splitlines() if l.startswith(f"identify 7 joints x {n_cases} cases, BLAS"))
        assert (
            f"{default} ms" in row and f"one thread {single} ms" in row and f"{ratio}x ({low}-{high})" in row
        )


PLAIN_IN = re.compile(
    r"^\s+(plain pipeline|identify, closed form|identify, default \(ML\))\s+([\d.]+) ms\s+([\d.]+)x"
)
PLAIN_CLI = re.compile(
    r"^\s+(plain pipeline|hardpoints, closed form|hardpoints, default \(ML\))\s+([\d.]+) s\s+([\d.]+)x"
    r"\s+peak\s+(\d+) MB\s+([\d.]+)x$"
)


def _plain_section() -> tuple[dict[str, tuple[str, ...]], dict[str, tuple[str, ...]]]:
    """bench_plain.py's lines in the run's block: from its in-process heading to the final table."""
    start = DOCS.index("in-process, 7 joints x 9 cases (examples/pseudo_mcpherson), with uncertainty")
    lines = DOCS[start : DOCS.index("\nbenchmark ", start)].splitlines()
    inside = {m.group(1): m.groups()[1:] for line in lines if (m := PLAIN_IN.match(line))}
    cli = {m.group(1): m.groups()[1:] for line in lines if (m := PLAIN_CLI.match(line))}
    return inside, cli


def test_the_plain_pipeline_ratios_are_the_quotients_of_the_figures_shown():
    """bench_plain.py's lines as docs/performance.md shows them: every ratio the quotient of the
    figures beside it, and the final table's four rows those figures."""
    inside, cli = _plain_section()
    assert len(inside) == 3 and len(cli) == 3
    anchor = inside["plain pipeline"][0]
    for ms, ratio in inside.values():
        assert _quotient_agrees(ratio, ms, anchor)
    seconds, _, peak, _ = cli["plain pipeline"]
    for s, time_ratio, mb, memory_ratio in cli.values():
        assert _quotient_agrees(time_ratio, s, seconds)
        assert _quotient_agrees(memory_ratio, mb, peak)
    table = DOCS.splitlines()
    for name, key in (("closed form", "identify, closed form"), ("default (ML)", "identify, default (ML)")):
        row = next(line for line in table if line.startswith(f"identify, {name} (7 joints x 9 cases"))
        assert f"{float(inside[key][0]):.2f} ms" in row and f"{inside[key][1]}x" in row
        row = next(line for line in table if line.startswith(f"CLI hardpoints, {name}, 100,000 cases"))
        s, time_ratio, mb, memory_ratio = cli[f"hardpoints, {name}"]
        assert f"{float(s):.2f} s, {mb} MB" in row and f"{time_ratio}x, {memory_ratio}x" in row
