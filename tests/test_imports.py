"""What starting the command line imports: heavy or optional modules load only when used (issue 20).

Each check runs in a fresh interpreter and reads its ``sys.modules``: a property of the imports,
not a timing. The modules named here cost the cold start of every command when imported at module
level (``benchmarks/bench_cli.py`` prints what each layer costs): scipy (the closed-form quantiles
of ``hardpoints._stats`` keep it off), pydantic and typer (the command line is on click; typer 0.29's
parameter checks imported pydantic when a command's parameters were parsed), rich (a table or a
progress bar on a terminal) and plotly (reports), threadpoolctl (BLAS's threads, on the first
identification), ``numpy.ma`` (which ``numpy.typing`` and ``np.unique`` import), ``hashlib``
(OpenSSL; the output lock's name) and ``zipfile`` beyond what the interpreter's start loads.
"""

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "pseudo_mcpherson"

#: Top-level packages (and numpy's submodules) that no start of the command line may import.
HEAVY = (
    "scipy",
    "pydantic",
    "pydantic_core",
    "rich",
    "plotly",
    "matplotlib",
    "threadpoolctl",
    "numpy.ma",
    "numpy.typing",
    "hashlib",
    "typer",
)


def _imported_after(code: str, heavy: tuple[str, ...] = HEAVY) -> set[str]:
    """The modules of ``heavy`` (or under them) that a fresh interpreter holds after ``code``."""
    script = (
        f"{code}\nimport sys\n"
        f"heavy = {heavy!r}\n"
        "found = (m for m in sys.modules if any(m == h or m.startswith(h + '.') for h in heavy))\n"
        "print('modules:', *sorted(found))"
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    last = done.stdout.splitlines()[-1].split()  # after whatever the code printed
    assert last[0] == "modules:", done.stdout
    return set(last[1:])


def test_the_check_sees_a_heavy_module_when_one_is_imported():
    # the property below is not vacuous: the same check finds what the code does import
    found = _imported_after("import numpy.ma, hashlib")
    assert found == {"numpy.ma", "numpy.ma.core", "numpy.ma.extras", "hashlib"}


@pytest.mark.parametrize("module", ["hardpoints", "hardpoints.cli"])
def test_importing_imports_no_heavy_module(module):
    assert _imported_after(f"import {module}") == set()


def test_the_top_level_help_imports_no_heavy_module():
    code = (
        "import contextlib, io\n"
        "import hardpoints.cli\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try:\n"
        "        hardpoints.cli.main(['--help'])\n"
        "    except SystemExit as done:\n"
        "        assert done.code in (0, None)"
    )
    assert _imported_after(code) == set()


def test_reading_a_measurement_csv_imports_no_heavy_module():
    # the reader's own np.unique would import numpy.ma: 20 ms of a small file's read
    code = (
        "import hardpoints as hp\n"
        f"m = hp.read_measurement({str(EXAMPLE / 'marks.csv')!r})\n"
        "assert m.points.shape[0] == 9"
    )
    assert _imported_after(code) == set()


def test_identifying_the_example_imports_neither_pydantic_nor_typer(tmp_path):
    # the whole command as a user runs it, its table printed: parsing its options imports no
    # validation library (typer 0.29 built a pydantic TypeAdapter for each of its parameters), and
    # a table printed into a pipe no rich (rich lays it out on a terminal only)
    code = (
        "import contextlib, io\n"
        "import hardpoints.cli\n"
        "with contextlib.redirect_stdout(io.StringIO()) as printed:\n"
        "    try:\n"
        f"        hardpoints.cli.main(['identify', {str(EXAMPLE / 'marks.csv')!r}, '-m', "
        f"{str(EXAMPLE / 'mechanism.toml')!r}, '-o', {str(tmp_path / 'result.json')!r}])\n"
        "    except SystemExit as done:\n"
        "        assert done.code in (0, None), done.code\n"
        "assert 'ball_front' in printed.getvalue()"
    )
    assert _imported_after(code, ("pydantic", "pydantic_core", "typer", "rich")) == set()
    assert (tmp_path / "result.json").is_file()


@pytest.mark.parametrize("estimator", ["closed-form", "maximum-likelihood"])
def test_identifying_the_example_imports_no_masked_arrays_or_hashlib(tmp_path, estimator):
    # np.median, np.unique and np.setdiff1d import numpy.ma on their first call (15 ms of CPU): the
    # identification's medians, chi-square table and sets of unknowns are written without them;
    # and the output lock's name is a CRC-32 (hashlib's OpenSSL: 5-8 ms)
    code = (
        "import contextlib, io\n"
        "import hardpoints.cli\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try:\n"
        f"        hardpoints.cli.main(['identify', {str(EXAMPLE / 'marks.csv')!r}, '-m', "
        f"{str(EXAMPLE / 'mechanism.toml')!r}, '-o', {str(tmp_path / 'result.json')!r}, "
        f"'--estimator', {estimator!r}])\n"
        "    except SystemExit as done:\n"
        "        assert done.code in (0, None), done.code"
    )
    assert _imported_after(code, ("numpy.ma", "scipy", "hashlib")) == set()
    assert (tmp_path / "result.json").is_file()
