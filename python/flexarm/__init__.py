"""flexarm: simulator and controller workbench for flexible two-link robot arms.

The physics runs in the Rust core (``flexarm._core``); this package is its Python
front: ``ArmParams``, ``ArmModel``, the geometrically exact ``ExactArmModel``,
``link_frequencies``, ``simulate_open_loop``, closed-loop ``simulate``/``simulate_many`` of
``scenarios`` (with your own controller: ``controllers``), the exception tree of
``flexarm.errors`` and the submodules ``analysis``, ``scenarios`` and ``optimize``.

Docstrings cite "SPEC x.y": sections of the project's specification, shipped with the
package as ``flexarm/docs/SPEC.md`` (``importlib.resources.files("flexarm") / "docs" /
"SPEC.md"``), the engineering reading of Doğan & Stefanopoulos, "Optimal Nonlinear
Control of Two-Link Flexible Arm with Adaptive Internal Model"; "eq. (n)" are that
paper's equations. Units are SI and given in brackets ([rad], [N m], [kg m²], ...).

The package is a house of rooms, each importing only from the rooms below it (checked
by ``lint-imports``, contracts in ``pyproject.toml``): ``errors``, ``progress`` →
``scenarios`` → ``model``, ``analysis`` → ``run`` → ``sweep``, ``optimize``, ``viz`` →
``paper`` → the command line (``cli``, ``demo``, ``reproduce``). ``plots``,
``kinematics`` and ``controllers`` are public paths that re-export ``viz.plots``,
``model.kinematics`` and ``run.controllers``; this ``__init__`` re-exports the names
above. Nothing inside the package imports this ``__init__``.
"""

from ._core import ArmModel, ArmParams, ExactArmModel, clamped_free_frequencies_analytic, link_frequencies
from ._core import __version__ as __version__
from .errors import FlexarmError, NumericalError, ParameterError, ShapeError, UnsupportedError
from .model.linearization import linearize, to_control
from .model.open_loop import OpenLoopResult, simulate_open_loop
from .run.result import Result, load
from .run.simulate import simulate, simulate_many
from .viz.animation import animate
from . import analysis, controllers, kinematics, plots, scenarios, sweep

__all__ = [
    "ArmModel",
    "ArmParams",
    "ExactArmModel",
    "FlexarmError",
    "NumericalError",
    "OpenLoopResult",
    "Result",
    "ParameterError",
    "ShapeError",
    "UnsupportedError",
    "analysis",
    "animate",
    "clamped_free_frequencies_analytic",
    "controllers",
    "kinematics",
    "linearize",
    "link_frequencies",
    "load",
    "optimize",
    "plots",
    "scenarios",
    "simulate",
    "simulate_many",
    "simulate_open_loop",
    "sweep",
    "to_control",
]


def __getattr__(name):
    # `optimize` is imported on first use, so that a problem there cannot break
    # `import flexarm` (and `import flexarm` does not import SciPy).
    if name == "optimize":
        import importlib

        return importlib.import_module(".optimize", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
