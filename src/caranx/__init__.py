"""caranx: design, simulate and build carangiform robotic fish.

The layers, in the order data flows through them:

- :mod:`caranx.design` and :mod:`caranx.presets`: frozen, validated design parameters;
- :mod:`caranx.wave`: the travelling body wave;
- :mod:`caranx.fit` and :mod:`caranx.table`: the M x N servo joint table;
- :mod:`caranx.reference`: periodic references of time (the table played smoothly or held);
- :mod:`caranx.kinematics`: D-H kinematics of the tail;
- :mod:`caranx.export`: firmware and data exports;
- :mod:`caranx.cli`: the ``caranx`` command.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from caranx.design import (
    BodyWave,
    CaudalFin,
    Design,
    FishDesign,
    Gait,
    Head,
    Hydro,
    Link,
    Servo,
    load_design,
    save_design,
)
from caranx.errors import CaranxError, DivergenceError, ParameterError, SimulationError
from caranx.presets import get_preset, preset_names
from caranx.table import JointTable, compute_joint_table, joint_table

try:
    __version__ = version("caranx")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0+unknown"

__all__ = [
    "BodyWave",
    "CaranxError",
    "CaudalFin",
    "Design",
    "DivergenceError",
    "FishDesign",
    "Gait",
    "Head",
    "Hydro",
    "JointTable",
    "Link",
    "ParameterError",
    "Servo",
    "SimulationError",
    "__version__",
    "compute_joint_table",
    "get_preset",
    "joint_table",
    "load_design",
    "preset_names",
    "save_design",
]
