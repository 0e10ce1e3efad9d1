"""BLAS's threads around ``identify`` (``hardpoints._blas``): limited to one inside, the caller's
setting restored after, exceptions included."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from threadpoolctl import threadpool_info, threadpool_limits

import hardpoints as hp
import hardpoints.pipeline
from hardpoints.testing import pseudo_mcpherson

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "pseudo_mcpherson"


def _blas_threads() -> set[int]:
    return {int(i["num_threads"]) for i in threadpool_info() if i["user_api"] == "blas"}


@pytest.fixture
def two_threads():
    """BLAS on 2 threads around the test (skipped where BLAS will not take 2: one core)."""
    with threadpool_limits(limits=2, user_api="blas"):
        if _blas_threads() != {2}:
            pytest.skip(f"BLAS runs {_blas_threads()} threads here, not 2: nothing to tell apart")
        yield


@pytest.mark.parametrize("handed", [False, True])
def test_blas_is_on_one_thread_inside_identify_and_as_it_was_after(two_threads, monkeypatch, handed):
    seen = []

    def spy(*args, **kwargs):
        seen.append(_blas_threads())
        raise RuntimeError("stop here")  # the caller's setting is restored after an exception too

    monkeypatch.setattr(hardpoints.pipeline, "_identify", spy)
    scene = pseudo_mcpherson(np.random.default_rng(0), noise_mm=0.02)
    measurement, mechanism = scene.measurement, scene.mechanism
    with pytest.raises(RuntimeError, match="stop here"):
        if handed:
            hardpoints.pipeline.identify_handed([measurement], mechanism)
        else:
            hp.identify(measurement, mechanism)
    assert seen == [{1}]
    assert _blas_threads() == {2}


def test_a_blas_loaded_after_the_first_identification_is_limited_too():
    # scipy's own OpenBLAS, loaded after the first call had found the libraries, was left on its
    # threads: the libraries are found again once a module has been imported since
    code = (
        "import sys, hardpoints as hp, hardpoints.pipeline\n"
        "from threadpoolctl import threadpool_info, threadpool_limits\n"
        f"m = hp.read_measurement({str(EXAMPLE / 'marks.csv')!r})\n"
        f"mech = hp.read_mechanism({str(EXAMPLE / 'mechanism.toml')!r})\n"
        "hp.identify(m, mech, estimator='closed_form', uncertainty='none')\n"
        "assert 'scipy' not in sys.modules\n"
        "import scipy.linalg\n"
        "seen = []\n"
        "def spy(*args, **kwargs):\n"
        "    blas = [i for i in threadpool_info() if i['user_api'] == 'blas']\n"
        "    seen.append([(i['filepath'], i['num_threads']) for i in blas])\n"
        "hardpoints.pipeline._identify = spy\n"
        "with threadpool_limits(limits=2, user_api='blas'):\n"
        "    outside = {i['num_threads'] for i in threadpool_info() if i['user_api'] == 'blas'}\n"
        "    hp.identify(m, mech)\n"
        "print(len(seen[0]), outside == {2}, *{n for _, n in seen[0]})\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    n_libraries, on_two, *threads = done.stdout.split()
    if int(n_libraries) < 2 or on_two != "True":
        pytest.skip(
            "scipy brings no BLAS of its own here, or BLAS will not take 2 threads: nothing to tell apart"
        )
    assert threads == ["1"], done.stdout
