"""Type stubs of wheelbot._native, the Rust extension (PyO3) behind the
wheelbot package. Import from ``wheelbot``, not from here."""

import os
from typing import Any, Dict, List, Literal, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

#: Observation columns: ``time``, the 22 real outputs of the variable
#: table, ``phase`` (0 rolling, 1 slipping, 2 flight), ``jumps``, ``landings``.
OUTPUTS: List[str]
#: The built-in references: ``"vertical-jump"``, ``"horizontal-jump"``,
#: ``"input"`` (the action or ``psi_dot_ref`` input).
REFERENCES: List[str]
#: The fastest ``psi_dot_ref`` the paper commands (rad/s): the Gymnasium
#: action bound and the designer's default limit.
PSI_DOT_MAX: float
VERSION: str

#: ``None``/"input", a built-in name, an (n, 2) array of (t, psi_dot_ref)
#: knots, or the path of a CSV file of such rows.
ReferenceLike = Union[None, str, "os.PathLike[str]", npt.ArrayLike]
#: A Params for all, a sequence of Params, or a dict of parameter columns.
ParamsLike = Union[None, "Params", Sequence["Params"], Mapping[str, Any]]
#: Which simulators: None (all), indices, or a bool mask.
Which = Union[None, Sequence[int], npt.NDArray[np.integer[Any]], npt.NDArray[np.bool_]]

class Params:
    """A run's parameters by their FMI names, the paper's defaults unless
    given. Immutable, hashable, picklable. Invalid values raise
    ``ParameterError`` (a ``ValueError``) naming the parameter, the value
    and the range, with the checks of ``wheelbot simulate --set``."""

    m_o: float
    m_p: float
    R: float
    l_p: float
    I_o: float
    g: float
    k_p: float
    tau_max: float
    K_t: float
    contact_model: int
    mu: float
    e_n: float
    v_bounce: float
    vel_p_gain: float
    vel_i_gain: float
    vel_limit: float
    iq_limit: float
    vel_increment: float
    observer_bw: float
    rtol: float
    h_max: float
    max_steps: int
    control_mode: int
    def __init__(self, **kwargs: Union[float, int]) -> None: ...
    def replace(self, **kwargs: Union[float, int]) -> "Params":
        """A copy with these parameters changed (checked as ``Params(...)``)."""
    def to_dict(self) -> Dict[str, Union[float, int]]:
        """Every parameter by name, in the variable table's order."""
    @staticmethod
    def names() -> Tuple[str, ...]:
        """The parameter names, in the variable table's order."""
    def __getattr__(self, name: str) -> Union[float, int]: ...
    def __eq__(self, other: object) -> bool: ...
    def __hash__(self) -> int: ...

class Sim:
    """One simulator, stepped by the caller as an FMU is: ``step(action,
    h)`` sets ``psi_dot_ref`` (or ``tau_cmd`` with ``control_mode=0``) and
    advances ``h`` s, locating every event inside; the same step sizes give
    WheelPendulum.fmu's outputs bit for bit."""

    def __init__(
        self, params: Optional[Params] = None, reference: ReferenceLike = None, dt: float = 0.01
    ) -> None: ...
    def reset(self) -> None:
        """Back to rest at t = 0 with the same parameters and reference."""
    def step(
        self,
        action: Optional[float] = None,
        h: Optional[float] = None,
        out: Optional[npt.NDArray[np.float64]] = None,
    ) -> npt.NDArray[np.float64]:
        """Sets the action, advances ``h`` (default ``dt``) and returns the
        outputs (``OUTPUTS`` order; into ``out`` if given). Raises
        ``InputError`` on a bad argument (nothing changes),
        ``SimulationError`` if the model cannot go on (nothing changes),
        ``StepBudgetError`` if ``max_steps`` ran out (it stands where it
        got to), ``SimulationEnded`` after the paper's model has landed."""
    @property
    def outputs(self) -> Dict[str, float]:
        """The outputs now, by name."""
    @property
    def time(self) -> float:
        """The master's clock (s): the sum of the steps."""
    @property
    def dt(self) -> float: ...
    @property
    def terminated(self) -> bool:
        """The run has ended (``contact_model=0``: at the first landing)."""
    @property
    def action_name(self) -> Optional[Literal["psi_dot_ref", "tau_cmd"]]: ...
    @property
    def liftoff_time(self) -> Optional[float]:
        """The first lift-off (s), located exactly; None until then."""
    @property
    def landing_time(self) -> Optional[float]:
        """The first landing (s); None until then."""
    @property
    def figures(self) -> Tuple[float, float, float]:
        """(first flight's apex, highest apex, landed flights' distance), m;
        the apexes NaN before the first lift-off."""
    @property
    def events(self) -> List[Tuple[str, float]]:
        """Events the latest step located: (kind, time), in order."""
    @property
    def params(self) -> Params: ...
    def get_state(self) -> bytes:
        """The simulator as bytes (the saved-state format the FMU's
        fmi2SerializeFMUstate uses: magic, format, model id, checksum)."""
    def set_state(self, state: bytes) -> None:
        """Restores a state of a simulator with the same parameters and
        reference; else ``StateError`` and nothing changes."""
    @staticmethod
    def from_state(state: bytes, dt: float = 0.01) -> "Sim":
        """A simulator made from a state (with its parameters)."""
    def copy(self) -> "Sim":
        """An independent copy that continues identically."""
    def __copy__(self) -> "Sim": ...
    def __deepcopy__(self, memo: Any) -> "Sim": ...

class BatchSim:
    """``n`` simulators stepped in lock-step on rayon's threads with the
    GIL released: ``step(actions)`` takes an (n,) array and writes (n,
    len(OUTPUTS)) observations into ``obs``, a live array."""

    def __init__(
        self,
        n: int,
        params: ParamsLike = None,
        reference: ReferenceLike = None,
        dt: float = 0.01,
        threads: Optional[int] = None,
    ) -> None: ...
    def __len__(self) -> int: ...
    @property
    def obs(self) -> npt.NDArray[np.float64]:
        """(n, len(OUTPUTS)), updated in place by step() and reset()."""
    @property
    def figures(self) -> npt.NDArray[np.float64]:
        """(n, 3): first apex, highest apex, landed distance (m). Live."""
    @property
    def terminated(self) -> npt.NDArray[np.bool_]:
        """(n,): the run has ended (held still until reset). Live."""
    @property
    def dt(self) -> float: ...
    @property
    def action_names(self) -> List[Optional[str]]: ...
    def step(
        self,
        actions: Optional[npt.ArrayLike] = None,
        h: Optional[float] = None,
        which: Which = None,
    ) -> npt.NDArray[np.float64]:
        """Sets each simulator's action and advances ``which`` (default all)
        by ``h`` (default ``dt``); returns ``obs``."""
    def reset(self, which: Which = None, params: ParamsLike = None) -> npt.NDArray[np.float64]:
        """Back to rest at t = 0 (new parameters if given); returns ``obs``."""
    def get_state(self, i: int) -> bytes: ...
    def set_state(self, i: int, state: bytes) -> None: ...
    def params(self, i: int) -> Params: ...
    def sim(self, i: int) -> Sim:
        """Simulator ``i`` as a Sim of its own (a copy)."""

def batch(
    params: ParamsLike = None,
    reference: ReferenceLike = None,
    t_end: float = 8.0,
    dt: float = 1e-3,
    objective: str = "total-distance",
    threads: Optional[int] = None,
    on_error: Literal["raise", "nan"] = "raise",
    base: Optional[Params] = None,
) -> Dict[str, Any]:
    """Whole runs in parallel; see ``wheelbot.batch``."""

def variables() -> List[Dict[str, Any]]:
    """The variable table: name, value_reference, type, causality, unit,
    min, max, description, in_params."""

def _simulate(
    params: Optional[Params], reference: ReferenceLike, t_end: float, output_interval: float
) -> Dict[str, Any]: ...
def _params_from_dict(d: Mapping[str, Any]) -> Params: ...
def _sim_from_state(state: bytes, dt: float) -> Sim: ...
