"""The exceptions of the wheelbot package: one hierarchy under WheelbotError.

Every error the package raises about the model or its arguments is a
``WheelbotError``; each kind is also the built-in exception a caller would
expect (a bad parameter is a ``ValueError``, a wrong dtype a ``TypeError``),
so ``except ValueError`` works too. A call that raises changes nothing,
except where said (``StepBudgetError``).
"""

from __future__ import annotations

__all__ = [
    "WheelbotError",
    "ParameterError",
    "ReferenceTableError",
    "InputError",
    "InputTypeError",
    "StateError",
    "SimulationError",
    "StepBudgetError",
    "SimulationEnded",
]


class WheelbotError(Exception):
    """Base class of every wheelbot exception."""


class ParameterError(WheelbotError, ValueError):
    """A parameter name or value: unknown, of the wrong type, outside its
    declared range, or in conflict with another (``l_p`` must be shorter
    than ``R``). The message names the parameter, the value and the range,
    as ``wheelbot simulate --set`` does."""


class ReferenceTableError(WheelbotError, ValueError):
    """A ``reference=``: not a built-in name, a bad table of knots, or a
    file that cannot be read."""


class InputError(WheelbotError, ValueError):
    """An argument's value: an array's shape, a NaN or infinite action, a
    step size, a simulator index."""


class InputTypeError(InputError, TypeError):
    """An argument's type: a dtype that is not a real number (bool,
    complex, strings, objects), an object that is no array."""


class StateError(WheelbotError, ValueError):
    """A state ``set_state`` refuses: not a wheelbot state, corrupt, of
    another version, inconsistent, or of a simulator with other parameters."""


class SimulationError(WheelbotError, RuntimeError):
    """The model could not go on: a state became non-finite, the contact
    problem had no unique solution, the integrator's step size underflowed.
    The simulator is as it was before the step."""


class StepBudgetError(SimulationError):
    """``max_steps`` integrator steps ran out inside one step: the
    simulator stands where it got to (its ``time`` says where)."""


class SimulationEnded(SimulationError):
    """A step of a run that has ended (``contact_model = 0``, the paper's
    model, ends at the first landing); ``reset()`` starts it again."""
