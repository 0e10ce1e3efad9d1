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

import importlib
from typing import TYPE_CHECKING, Any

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

if TYPE_CHECKING:
    from .io import (
        read_label_map_csv,
        read_measurement,
        read_measurement_iges,
        write_joint_table_csv,
        write_measurement_csv,
        write_measurement_iges,
        write_result_iges,
        write_result_json,
    )
    from .io.mechanism import read_mechanism
    from .io.result import read_result
    from .measurement import Measurement
    from .mechanism import JointSpec, Mechanism
    from .options import IdentifyOptions, ReadOptions
    from .pipeline import identify
    from .result import JointResult, JointUncertainty, PartFit, Result

#: The public names beside the errors, each with the module that defines it, imported on first use
#: (PEP 562): ``import hardpoints`` costs this file and the errors, and ``hp.identify`` imports the
#: pipeline, so that a command that needs less (``hardpoints --help``) does not import it.
_LAZY = {
    "read_measurement": "io",
    "write_joint_table_csv": "io",
    "write_measurement_csv": "io",
    "write_result_json": "io",
    "read_measurement_iges": "io",
    "write_measurement_iges": "io",
    "write_result_iges": "io",
    "read_label_map_csv": "io",
    "read_mechanism": "io.mechanism",
    "read_result": "io.result",
    "Measurement": "measurement",
    "JointSpec": "mechanism",
    "Mechanism": "mechanism",
    "IdentifyOptions": "options",
    "ReadOptions": "options",
    "identify": "pipeline",
    "JointResult": "result",
    "JointUncertainty": "result",
    "PartFit": "result",
    "Result": "result",
}


def __getattr__(name: str) -> Any:
    # A public name (kept once found) or a subpackage (``hp.io``, ``hp.joints``), imported on first use.
    if name in _LAZY:
        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    if not name.startswith("__"):
        try:
            return importlib.import_module(f".{name}", __name__)
        except ModuleNotFoundError as error:
            if error.name != f"{__name__}.{name}":
                raise
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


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
