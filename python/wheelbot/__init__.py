"""wheelbot: the dynamics of a pendulum-driven rolling, jumping wheel robot,
at Rust speed.

The same library as the ``wheelbot`` command and the WheelPendulum FMU,
from Python: ``Params`` (every parameter by its FMI name, checked as
``--set`` checks it), ``simulate`` (the run of ``wheelbot simulate``),
``Sim`` (a stepper, the FMU's steps bit for bit), ``batch`` (many runs in
parallel), ``BatchSim`` (many simulators in lock-step) and the Gymnasium
environment ``wheelbot/Jump-v0`` (registered when gymnasium is installed).
"""

from __future__ import annotations

import os
from typing import Any, Literal, Optional, Union

import numpy as np

from . import errors
from ._native import (
    OUTPUTS,
    PSI_DOT_MAX,
    REFERENCES,
    VERSION,
    BatchSim,
    Params,
    Sim,
    _simulate,
    variables,
)
from ._native import batch as _batch
from ._result import SimResult
from .errors import (
    InputError,
    InputTypeError,
    ParameterError,
    ReferenceTableError,
    SimulationEnded,
    SimulationError,
    StateError,
    StepBudgetError,
    WheelbotError,
)

__version__ = VERSION

__all__ = [
    "OUTPUTS",
    "PSI_DOT_MAX",
    "REFERENCES",
    "BatchSim",
    "Params",
    "Sim",
    "SimResult",
    "batch",
    "simulate",
    "variables",
    "errors",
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

Reference = Union[None, str, "os.PathLike[str]", np.ndarray, Any]


def simulate(
    params: Optional[Params] = None,
    reference: Reference = "vertical-jump",
    t_end: float = 8.0,
    output_interval: float = 1e-3,
) -> SimResult:
    """Runs the model as ``wheelbot simulate`` does, with the GIL released.

    ``reference`` is a built-in name (``"vertical-jump"``,
    ``"horizontal-jump"``), an (n, 2) array of ``(t, psi_dot_ref)`` knots
    (linear between them, a repeated time a step), or the path of a CSV
    file of such rows (``--reference-file``). The outputs are reported at
    ``k * output_interval`` up to ``t_end`` and at every located event;
    the paper's model (``contact_model=0``) ends at the first landing.
    Equal, bit for bit, to ``wheelbot simulate``'s CSV and summary.
    """
    return SimResult(_simulate(params, reference, float(t_end), float(output_interval)))


def batch(
    params: Any = None,
    reference: Reference = "vertical-jump",
    t_end: float = 8.0,
    dt: float = 1e-3,
    objective: str = "total-distance",
    threads: Optional[int] = None,
    on_error: Literal["raise", "nan"] = "raise",
    base: Optional[Params] = None,
) -> "dict[str, Any]":
    """Runs many simulations in parallel (rayon threads, the GIL released;
    Ctrl-C stops it promptly with ``KeyboardInterrupt``).

    ``params``: a ``Params``, a list of them, or a dict of parameter
    columns (``{"mu": np.linspace(0.2, 1, 100), "e_n": 0.3}``, arrays of
    one length, scalars for every run) over ``base`` (default: the
    defaults). Every run is ``wheelbot::design::evaluate`` (what ``cargo
    bench --bench throughput`` measures and ``wheelbot optimize`` ranks) on
    the grid ``k * dt`` to ``t_end``; its flights are ``simulate``'s.
    ``objective`` is ``optimize``'s: ``"total-distance"`` (the default)
    and ``"max-apex"`` run to ``t_end``, so that every column equals
    ``simulate``'s summary; ``"first-apex"`` and ``"flight-distance:K"``
    stop once decided (faster; the columns then cover the run so far).

    Returns a dict of arrays, one entry per run: ``liftoff_time``,
    ``landing_time`` (the first's, s; NaN if none), ``apex_y`` (m),
    ``apex_body_lengths`` (first flight), ``max_apex_body_lengths``,
    ``distance`` and ``distance_body_lengths`` (landed flights' total),
    ``jumps``, ``landings`` (int), ``end_time``, ``score`` and ``value``
    (the objective's, as ``optimize`` ranks), and ``error`` (a list: None,
    or the message of a run that failed with ``on_error="nan"``).
    """
    return _batch(params, reference, t_end, dt, objective, threads, on_error, base)


def _register() -> None:
    """Registers ``wheelbot/Jump-v0`` with Gymnasium if it is installed
    (the environment's module is imported only by ``gymnasium.make``)."""
    try:
        from gymnasium.envs.registration import register, registry
    except ImportError:
        return
    if "wheelbot/Jump-v0" not in registry:
        register(
            id="wheelbot/Jump-v0",
            entry_point="wheelbot.envs:JumpEnv",
            vector_entry_point="wheelbot.envs:JumpVectorEnv",
        )


_register()
