"""flexarm's exception tree. Every error raised by the Rust core arrives as one of these.

``FlexarmError`` is the root; the concrete classes also derive from the matching
built-in so that ``except ValueError`` keeps working.
"""


class FlexarmError(Exception):
    """Root of every error raised by flexarm."""


class ParameterError(FlexarmError, ValueError):
    """A parameter is out of its allowed range; the message names the field and the range."""


class ShapeError(FlexarmError, ValueError):
    """An array has the wrong shape; the message names the argument and the expected shape."""


class NumericalError(FlexarmError, ArithmeticError):
    """A numerical operation failed (e.g. a mass matrix that is not positive definite)."""


class UnsupportedError(FlexarmError, ValueError):
    """The request cannot be handled as asked (e.g. an explicit method on a stiff model)."""


class FormatError(FlexarmError, ValueError):
    """A file is not in the format expected (e.g. a corrupt result file); the message names it."""


class CostWarning(UserWarning):
    """Root of the warnings about an optimisation's cost."""


class FlatCostWarning(CostWarning):
    """Tuning left the cost unchanged (tuned and baseline equal to 5 significant digits):
    the cost is flat in the chosen gains and bounds, or the budget is too small."""


class FailedCostWarning(CostWarning):
    """The best cost found is a failed (penalised) evaluation: no candidate run succeeded."""
