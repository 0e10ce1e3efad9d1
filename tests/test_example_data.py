"""The shipped example data sets are what ``examples/make_examples.py`` writes, on any CPU.

The generator is run into a temporary folder and every file compared with the shipped one: the
text between numbers must be identical, and each number must agree within a tolerance far below
anything the data mean (1e-8 mm on coordinates of metres, 1e-10 relative), because the last bits of
a floating-point result differ from one CPU's kernels to another's.
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).parents[1] / "examples"
NUMBER = re.compile(r"-?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
ABS, REL = 1e-8, 1e-10


def _make_examples():
    spec = importlib.util.spec_from_file_location("make_examples", EXAMPLES / "make_examples.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def differences(shipped: str, made: str) -> list[str]:
    """Where two texts differ: words that are not equal, or numbers further apart than the tolerance."""
    a, b = NUMBER.split(shipped), NUMBER.split(made)
    x, y = NUMBER.findall(shipped), NUMBER.findall(made)
    if a != b or len(x) != len(y):
        first = next((k for k, (p, q) in enumerate(zip(a, b)) if p != q), min(len(a), len(b)))
        return [
            f"text differs near {a[first][:60]!r} / {b[first][:60]!r}"
            if first < min(len(a), len(b))
            else "length"
        ]
    return [f"{p} != {q}" for p, q in zip(x, y) if abs(float(p) - float(q)) > ABS + REL * abs(float(p))]


def test_differences_sees_words_and_numbers():
    assert differences("x,1.0000000000001,abc", "x,1.0,abc") == []
    assert differences("x,1.001,abc", "x,1.0,abc") == ["1.001 != 1.0"]
    assert differences("x,1.0,abc", "x,1.0,abd") != []
    assert differences('"seed": 2027', '"seed": 2028') == ["2027 != 2028"]


@pytest.fixture(scope="module")
def made(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("examples")
    _make_examples().main(root)
    return root


@pytest.mark.parametrize(
    "name",
    [
        "pseudo_mcpherson/marks.csv",
        "pseudo_mcpherson/mechanism.toml",
        "pseudo_mcpherson/truth.json",
        "mcpherson_fit/marks.csv",
        "mcpherson_fit/loads.csv",
        "mcpherson_fit/corner.toml",
        "mcpherson_fit/truth.json",
    ],
)
def test_shipped_example_is_what_the_generator_writes(made, name):
    shipped = (EXAMPLES / name).read_text(encoding="utf-8")
    written = (made / name).read_text(encoding="utf-8")
    if name.endswith("truth.json"):
        shipped, written = (_without_solver_residuals(text) for text in (shipped, written))
    assert differences(shipped, written) == []


def _without_solver_residuals(text: str) -> str:
    """A truth file's text without the simulator's residuals at its solution, each checked below the
    solver's tolerance instead: they are what Newton's method leaves at convergence (round-off, 1e-8
    N*mm of moment), which depends on the path of its iterations and on the CPU, not the data."""
    import json

    from hardpoints.sim._solver import TOLERANCES

    truth = json.loads(text)
    residuals = truth.get("simulation", {}).pop("residuals", None)
    if residuals is not None:
        for key, tolerance in (
            ("force_N", TOLERANCES["force"]),
            ("moment_Nmm", TOLERANCES["moment"]),
            ("constraint_mm", TOLERANCES["length"]),
            ("constraint_rad", TOLERANCES["angle"]),
        ):
            assert max(residuals[key]) < tolerance, (key, residuals[key])
    return json.dumps(truth, indent=1)


def test_generator_writes_only_the_shipped_files(made):
    written = sorted(p.relative_to(made).as_posix() for p in made.rglob("*") if p.is_file())
    shipped = sorted(
        p.relative_to(EXAMPLES).as_posix()
        for folder in ("pseudo_mcpherson", "mcpherson_fit")
        for p in (EXAMPLES / folder).iterdir()
        if p.is_file()
    )
    assert written == shipped
