"""hardpoints: recover the joints of an assembled mechanism from CMM measurements of its parts.

Marks (3 or more per part) are measured in a reference load case and in several other load
cases. From those coordinates alone hardpoints fits every part's rigid motion, the motion of
each part seen from the part it is joined to, and locates each joint: ball-joint centres,
revolute and cylindrical axes, sphere-on-line joints (tie-rod inner joint, McPherson strut),
rubber-bushing centres.

Conventions, everywhere in the package
--------------------------------------
- Lengths are millimetres.
- Arrays have the batch dimension first: points ``(..., 3)``, rotations ``(..., 3, 3)``,
  marks ``(L, P, M, 3)`` for L load cases, P parts, M marks.
- ``R_a_b, t_a_b`` map coordinates in frame b to frame a: ``x_a = R_a_b @ x_b + t_a_b``.
  ``world`` is the CMM frame of a load case; a part's frame coincides with it in the
  reference load case. For a joint between S1 and S2, ``R_1_2, t_1_2`` is the motion of S2
  seen from S1 (the paper's R2/1, t2/1).

Example
-------
>>> import hardpoints as hp
>>> m = hp.read_measurement("examples/pseudo_mcpherson/marks.csv")     # doctest: +SKIP
>>> mech = hp.read_mechanism("examples/pseudo_mcpherson/mechanism.toml")  # doctest: +SKIP
>>> result = hp.identify(m, mech)                                       # doctest: +SKIP

The options of an identification are one checked object, :class:`IdentifyOptions`: the keywords
of :func:`identify` build it (``hp.identify(m, mech, noise_mm=0.02)``), or it is given whole
(``hp.identify(m, mech, options=hp.IdentifyOptions(noise_mm=0.02))``).
"""

from __future__ import annotations

__version__ = "0.1.0"

from .errors import (
    HardpointsError,
    IdentificationError,
    InputError,
    MeasurementError,
    MechanismError,
    OptionError,
    OutputError,
)
from .io import read_measurement, write_joint_table_csv, write_measurement_csv, write_result_json
from .io.mechanism import read_mechanism
from .io.result import read_result
from .measurement import Measurement
from .mechanism import JointSpec, Mechanism
from .options import IdentifyOptions, ReadOptions
from .pipeline import identify
from .result import JointResult, JointUncertainty, PartFit, Result


def __getattr__(name: str):
    # IGES reading and writing load on first use (PEP 562): ``hp.write_result_iges(...)``.
    if name in ("read_measurement_iges", "write_measurement_iges", "write_result_iges", "read_label_map_csv"):
        from . import io

        return getattr(io, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "__version__",
    "HardpointsError",
    "IdentificationError",
    "InputError",
    "MeasurementError",
    "MechanismError",
    "OptionError",
    "OutputError",
    "identify",
    "IdentifyOptions",
    "ReadOptions",
    "read_measurement",
    "write_joint_table_csv",
    "write_measurement_csv",
    "write_result_json",
    "read_measurement_iges",
    "read_label_map_csv",
    "write_measurement_iges",
    "write_result_iges",
    "Measurement",
    "JointSpec",
    "Mechanism",
    "read_mechanism",
    "JointResult",
    "JointUncertainty",
    "PartFit",
    "Result",
    "read_result",
]
