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
"""

from . import _core
from ._core import ArmModel, ArmParams, ExactArmModel, clamped_free_frequencies_analytic, link_frequencies
from .errors import FlexarmError, NumericalError, ParameterError, ShapeError, UnsupportedError
from .model.open_loop import OpenLoopResult, simulate_open_loop
from .run.result import Result, load
from .run.simulate import simulate, simulate_many
from .model.linearization import linearize, to_control
from . import analysis, controllers, kinematics, scenarios, sweep
from . import plots
from .viz.animation import animate

__version__ = _core.__version__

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
    # `import flexarm`.
    if name == "optimize":
        import importlib

        return importlib.import_module(".optimize", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
