"""The options of an identification, declared and checked once (``hardpoints.options``): every bad
value is refused by the object with a message naming the option, and identify, run_batch and both
commands refuse it with the same words."""

import dataclasses
import inspect
import math
import re
from pathlib import Path

import numpy as np
import pytest

import hardpoints as hp
from hardpoints.batch import run_batch
from hardpoints.options import IdentifyOptions, ReadOptions, check_option
from hardpoints.pipeline import identify
from hardpoints.testing import pseudo_mcpherson

# ---------------------------------------------------------------------------------- one object, one check
BAD_IDENTIFY = [
    ("noise_mm", -1.0, "noise_mm = -1.0: must be at least 0 mm"),
    ("noise_mm", math.inf, "noise_mm = inf: must be a finite number of mm"),
    ("noise_mm", 1e300, "noise_mm = 1e+300: must be at most 100 mm"),
    ("max_sigma_mm", 0.0, "max_sigma_mm = 0.0: must be greater than 0"),
    ("max_sigma_mm", math.nan, "max_sigma_mm = nan: must be a finite number of mm"),
    ("solver", "fast", "unknown solver 'fast': expected default or paper"),
    ("uncertainty", "exact", "unknown uncertainty 'exact': expected first_order or none"),
    ("monte_carlo", -5, "monte_carlo = -5: must be at least 0"),
    ("monte_carlo", 1, "monte_carlo = 1: give 0 (no Monte Carlo check) or at least 2 draws"),
    # the Monte Carlo check re-runs the closed form; the default estimator is the maximum likelihood
    (
        "monte_carlo",
        20,
        "monte_carlo = 20 with estimator = 'maximum_likelihood' (the default): the Monte Carlo check re-runs "
        "the closed form; name estimator = 'closed_form' (on the command line, --estimator closed-form)",
    ),
    ("seed", -1, "seed = -1: must be at least 0"),
    ("seed", 2**128, f"seed = {2**128}: must be below 2**128"),
]
BAD_READ = [
    ("frames", "5", "frames = '5': expected frame numbers A:B, A: or :B, e.g. 1:500"),
    ("frames", ":", "frames = ':': expected frame numbers A:B, A: or :B"),
    ("frames", "-1:4", "frames = '-1:4': expected frame numbers"),
    ("frames", "7:3", "frames = '7:3': the first frame is after the last"),
    ("frames", (7, 3), "frames = (7, 3): the first frame is after the last"),
    ("frames", (1, 2, 3), "frames = (1, 2, 3): expected (first, last), either may be None, or 'A:B'"),
    ("every", 0, "every = 0: must be at least 1"),
    ("unknown_labels", "skip", "unknown unknown_labels 'skip': expected error or ignore"),
    ("format", "CSV", "unknown format 'CSV': expected csv or iges"),
    (
        "format",
        "c3d",
        "unknown format 'c3d': C3D is read from its .c3d file, not from a stream; expected csv",
    ),
]


@pytest.mark.parametrize(("options", "name", "value", "message"), [
    *((IdentifyOptions, *case) for case in BAD_IDENTIFY), *((ReadOptions, *case) for case in BAD_READ),
])  # fmt: skip
def test_the_object_refuses_a_bad_value_naming_the_option(options, name, value, message):
    with pytest.raises(hp.OptionError, match="^" + re.escape(message)) as caught:
        options(**{name: value})
    assert caught.value.option == name
    assert isinstance(caught.value, hp.IdentificationError)  # what identify raised before: still caught
    assert str(caught.value).startswith((f"{name} = ", f"unknown {name} "))


@pytest.mark.parametrize(
    ("options", "name", "value", "message"),
    [
        (IdentifyOptions, "noise_mm", "0.02", "noise_mm must be a number of mm, got str '0.02'"),
        (IdentifyOptions, "max_sigma_mm", None, "max_sigma_mm must be a number of mm, got NoneType None"),
        (IdentifyOptions, "monte_carlo", 10.0, "monte_carlo must be an integer, got float 10.0"),
        (IdentifyOptions, "seed", 1.5, "seed must be an integer, got float 1.5"),
        (IdentifyOptions, "keep_outliers", 1, "keep_outliers must be True or False, got int 1"),
        (IdentifyOptions, "reference", 1.5, r"reference must be a load-case label \(a str\), got float 1.5"),
        (ReadOptions, "every", 2.0, "every must be an integer, got float 2.0"),
        (ReadOptions, "label_map", 3, "label_map must be a path, got int 3"),
    ],
)
def test_a_value_of_the_wrong_type_is_a_type_error_naming_the_option(options, name, value, message):
    with pytest.raises(TypeError, match="^" + message):
        options(**{name: value})


def test_values_are_converted_once_numpy_scalars_included():
    options = IdentifyOptions(
        reference=np.int64(14),
        noise_mm=np.float64(0.02),
        max_sigma_mm=math.inf,
        keep_outliers=np.bool_(True),
        estimator="closed_form",  # (the Monte Carlo check re-runs it)
        monte_carlo=np.int64(10),
        seed=np.uint64(3),
    )
    assert options.reference == "14"  # a C3D frame number, as its label
    assert type(options.noise_mm) is float and type(options.monte_carlo) is int and type(options.seed) is int
    assert options.keep_outliers is True and options.max_sigma_mm == math.inf
    assert ReadOptions(frames="3:").frames == (3, None)
    assert ReadOptions(frames=" :12 ").frames == (None, 12)
    assert ReadOptions(frames=[np.int64(2), 9]).frames == (2, 9)


def test_the_options_are_frozen():
    options = IdentifyOptions()
    with pytest.raises(dataclasses.FrozenInstanceError):
        options.noise_mm = -1.0  # type: ignore[misc]


def test_each_identify_keyword_is_an_option_with_the_same_default():
    # identify's keywords and the options object list the same options, with the same defaults: an
    # option added to one and not the other fails here
    keywords = {
        name: p.default
        for name, p in inspect.signature(identify).parameters.items()
        if p.kind is p.KEYWORD_ONLY and name not in ("options", "progress")
    }
    defaults = IdentifyOptions()
    assert keywords == {f.name: getattr(defaults, f.name) for f in dataclasses.fields(IdentifyOptions)}


def test_options_and_keywords_together_are_refused():
    scene = pseudo_mcpherson(np.random.default_rng(0))
    with pytest.raises(TypeError, match="not both .options and solver given"):
        identify(scene.measurement, scene.mechanism, options=IdentifyOptions(), solver="paper")
    with pytest.raises(TypeError, match="options must be an IdentifyOptions, got dict"):
        identify(scene.measurement, scene.mechanism, options={"solver": "paper"})
    with pytest.raises(TypeError, match="not both .options and noise_mm given"):
        run_batch("none/*.csv", output_dir="x", mechanism="m.toml", options=IdentifyOptions(), noise_mm=0.1)


def test_identify_with_the_options_object_is_identify_with_the_keywords():
    scene = pseudo_mcpherson(np.random.default_rng(2), noise_mm=0.02)
    keywords = hp.identify(scene.measurement, scene.mechanism, noise_mm=0.02, uncertainty="none")
    given = hp.identify(
        scene.measurement, scene.mechanism, options=hp.IdentifyOptions(noise_mm=0.02, uncertainty="none")
    )
    assert given.noise_mm == keywords.noise_mm == 0.02 and given.uncertainty_method == "none"
    for a, b in zip(given.joints, keywords.joints):
        assert np.array_equal(a.location, b.location, equal_nan=True), a.name


def test_one_option_is_checked_by_its_declared_constraint_alone():
    assert check_option(IdentifyOptions, "noise_mm", np.float64(0.5)) == 0.5
    with pytest.raises(hp.OptionError, match="^noise_mm = 200.0: must be at most 100 mm") as caught:
        check_option(IdentifyOptions, "noise_mm", 200.0)
    assert caught.value.option == "noise_mm" and caught.value.usage == "200.0: must be at most 100 mm"


# ---------------------------------------------------------------------------------- the same words everywhere
#: option, its value in Python, the command line's option and text: every value the command line parses
#: and the options object refuses.
REFUSED_EVERYWHERE = [
    ("noise_mm", math.inf, "--noise-mm", "inf"),
    ("noise_mm", 1e300, "--noise-mm", "1e300"),
    ("noise_mm", -0.1, "--noise-mm", "-0.1"),
    ("max_sigma_mm", -1.0, "--max-sigma-mm", "-1"),
    ("max_sigma_mm", math.nan, "--max-sigma-mm", "nan"),
    ("solver", "fast", "--solver", "fast"),
    ("monte_carlo", 1, "--monte-carlo", "1"),
    ("monte_carlo", 20, "--monte-carlo", "20"),  # with the default estimator
    ("seed", 2**128, "--seed", str(2**128)),
]


@pytest.mark.parametrize(("name", "value", "flag", "text"), REFUSED_EVERYWHERE)
def test_identify_batch_and_both_commands_refuse_a_bad_option_with_the_same_words(
    cli, tmp_path, name, value, flag, text
):
    scene = pseudo_mcpherson(np.random.default_rng(0))
    with pytest.raises(hp.OptionError) as in_identify:
        hp.identify(scene.measurement, scene.mechanism, **{name: value})
    with pytest.raises(hp.OptionError) as in_batch:  # before any work: no dask needed, no folder made
        run_batch("cars/*/marks.csv", output_dir=tmp_path / "results", mechanism="m.toml", **{name: value})
    assert str(in_batch.value) == str(in_identify.value)
    assert not (tmp_path / "results").exists()
    words = f"Invalid value for '{flag}': {in_identify.value.usage} (see hardpoints"
    assert str(in_identify.value).endswith(in_identify.value.usage)
    commands = [
        ("identify", "marks.csv", "-m", "m.toml"),
        ("batch", "cars/*/marks.csv", "-m", "m.toml", "-o", "r"),
    ]
    for command in commands:
        out = cli(*command, flag, text, cwd=tmp_path)
        assert out.code == 2, out.stderr
        out.one_line_error(words)
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_the_reading_options_reach_the_command_line_under_their_names(cli, tmp_path):
    for name, value, _ in BAD_READ:
        if not isinstance(value, str) or name == "format":
            continue
        flag = "--" + name.replace("_", "-")
        out = cli("identify", "trial.c3d", "-m", "m.toml", flag, value, cwd=tmp_path)
        assert out.code == 2, (flag, value, out.stderr)
        with pytest.raises(hp.OptionError) as caught:
            ReadOptions(**{name: value})
        out.one_line_error(f"Invalid value for '{flag}': {caught.value.usage}")
    assert not Path(tmp_path / "trial.c3d").exists()
