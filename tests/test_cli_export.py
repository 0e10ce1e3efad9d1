"""hardpoints export: what it writes, what it refuses before any work, what it warns of."""

from __future__ import annotations

import json

import numpy as np
import pytest

import hardpoints as hp
from hardpoints.io.model import read_model


@pytest.fixture(scope="module")
def corner(tmp_path_factory):
    """marks.csv, marks.mechanism.toml and result.json of the built-in mcpherson, as the README makes them."""
    from hardpoints import io, sim

    folder = tmp_path_factory.mktemp("export")
    simulation = sim.simulate(read_model("mcpherson"), fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0])
    io.write_simulation(simulation, folder / "marks.csv")
    result = hp.identify(simulation.measurement, simulation.mechanism)
    hp.write_result_json(result, folder / "result.json")
    return folder, result


def test_export_writes_the_file_and_the_warnings(cli, corner, tmp_path):
    folder, result = corner
    out = tmp_path / "corner.json"
    run = cli(
        "export",
        folder / "result.json",
        "--format",
        "chrono",
        "--output",
        out,
        "-m",
        folder / "marks.mechanism.toml",
    )
    assert run.code == 0, run.stderr
    assert f"wrote {out}" in run.stdout
    data = json.loads(out.read_text())
    np.testing.assert_allclose(
        data["Tierod"]["Location Upright"], result.joint("tie_rod_outer").location / 1000.0, rtol=0, atol=1e-9
    )
    warnings = [line for line in run.stderr.splitlines() if line]
    assert warnings and all(line.startswith("hardpoints: warning: ") for line in warnings)
    assert any("spindle.mass_kg" in line and "placeholders" in line for line in warnings)


def test_export_to_standard_output(cli, corner):
    folder, _ = corner
    run = cli("export", folder / "result.json", "--format", "adams", "--output", "-")
    assert run.code == 0, run.stderr
    assert run.stdout.startswith("$---") and "[HARDPOINT]" in run.stdout
    assert "wrote standard output" in run.stderr


def test_export_refuses_to_write_over_its_input(cli, corner, snapshot):
    folder, _ = corner
    before = snapshot(folder)
    for target in ("result.json", "marks.mechanism.toml"):
        run = cli(
            "export",
            folder / "result.json",
            "--format",
            "adams",
            "-o",
            folder / target,
            "-m",
            folder / "marks.mechanism.toml",
        )
        assert run.code == 1
        run.one_line_error(str(folder / target), "never writes over its inputs")
    assert snapshot(folder) == before
    fit = folder / "fit.json"  # a fit given with --fit is an input too
    fit.write_text("{}")
    before = snapshot(folder)
    run = cli("export", folder / "result.json", "--format", "chrono", "-o", fit, "--fit", fit)
    assert run.code == 1
    run.one_line_error(str(fit), "never writes over its inputs")
    assert snapshot(folder) == before
    run = cli("export", folder / "result.json", "--format", "chrono", "-o", folder / "c.json", "--fit", fit)
    assert run.code == 1 and not (folder / "c.json").exists()  # a fit.json that is not one: refused
    assert run.stderr.startswith(f"hardpoints: error: {fit}") and len(run.stderr.splitlines()) == 1
    fit.unlink()


def test_export_checks_its_output_before_any_work(cli, tmp_path):
    run = cli("export", tmp_path / "missing.json", "--format", "adams", "-o", tmp_path / "no" / "x.hpt")
    assert run.code == 1
    run.one_line_error("no such folder")


@pytest.mark.parametrize(
    ("option", "value", "fragment"),
    [
        ("--format", "csv", "expected one of adams, chrono, open-kinematics"),
        ("--side", "up", "expected left or right"),
    ],
)
def test_export_usage_errors(cli, corner, tmp_path, option, value, fragment):
    folder, _ = corner
    args = {"--format": "adams", "--side": "left", option: value}
    run = cli("export", folder / "result.json", "-o", tmp_path / "x", *[a for kv in args.items() for a in kv])
    assert run.code == 2
    run.one_line_error(fragment)
    assert not (tmp_path / "x").exists()


def test_export_of_a_mechanism_with_a_bad_export_name(cli, corner, tmp_path):
    folder, _ = corner
    mechanism = tmp_path / "m.toml"
    text = (folder / "marks.mechanism.toml").read_text()
    mechanism.write_text(text.replace('name = "strut"\n', 'name = "strut"\nexport_name = "top mount"\n', 1))
    run = cli(
        "export", folder / "result.json", "--format", "adams", "-o", tmp_path / "x.hpt", "-m", mechanism
    )
    assert run.code == 1
    run.one_line_error(str(mechanism), "joint 'strut'", "export_name must be a plain identifier")
    assert not (tmp_path / "x.hpt").exists()
