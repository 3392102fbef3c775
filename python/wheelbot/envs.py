"""Gymnasium environments of the robot's jump: ``wheelbot/Jump-v0``
(``JumpEnv``, over a ``Sim``) and its native vector environment
(``JumpVectorEnv``, over a ``BatchSim``: no Python loop per simulator).

The agent sets the pendulum's speed reference ``psi_dot_ref`` (rad/s, the
paper's proportional controller, or the driver's velocity loop with
``control_mode=2``) or, with ``control_mode=0``, the motor torque
``tau_cmd`` (N m), once per control step ``dt``; the robot starts at rest.
Rewards are the increments of a jump's figure in body lengths (the hoop's
diameter ``2 R``), so that an episode's return is the figure itself:

- ``"first-apex"``: the first flight's apex height (of the hoop centre);
- ``"max-apex"``: the highest apex of all flights;
- ``"distance"``: the hoop centre's travel in ``+x`` over the landed flights.

An episode terminates at the ``max_landings``-th landing (or when the
paper's model, ``contact_model=0``, ends at its first) and is truncated at
``t_max`` seconds.
"""

from __future__ import annotations

from typing import Any, Dict, Optional, Tuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ._native import OUTPUTS, PSI_DOT_MAX, BatchSim, Params, Sim
from .errors import InputError

__all__ = ["JumpEnv", "JumpVectorEnv", "OBSERVATION", "REWARDS"]

#: The observation vector's entries (SI units; ``phase`` 0 rolling, 1
#: slipping, 2 flight; ``time`` in s).
OBSERVATION: Tuple[str, ...] = (
    "x",
    "y",
    "phi",
    "theta",
    "psi",
    "x_dot",
    "y_dot",
    "phi_dot",
    "theta_dot",
    "psi_dot",
    "tau",
    "phase",
    "time",
)
_COLS = np.array([OUTPUTS.index(n) for n in OBSERVATION])
_LANDINGS = OUTPUTS.index("landings")
_TIME = OUTPUTS.index("time")

#: Reward names and the figure (column of ``Sim.figures``) each is the
#: increment of.
REWARDS: Dict[str, int] = {"first-apex": 0, "max-apex": 1, "distance": 2}


def _settings(
    params: Optional[Params], reward: str, dt: float, t_max: float, max_landings: int
) -> Tuple[Params, int]:
    if reward not in REWARDS:
        raise InputError(f"reward must be one of {', '.join(REWARDS)}, got {reward!r}")
    if not (np.isfinite(dt) and dt > 0):
        raise InputError(f"dt must be positive and finite, got {dt}")
    if not (np.isfinite(t_max) and t_max >= dt):
        raise InputError(f"t_max must be finite and at least dt, got {t_max}")
    if int(max_landings) != max_landings or max_landings < 1:
        raise InputError(f"max_landings must be a whole number >= 1, got {max_landings}")
    return (params if params is not None else Params()), REWARDS[reward]


def _action_space(p: Params) -> spaces.Box:
    high = p.tau_max if p.control_mode == 0 else PSI_DOT_MAX
    return spaces.Box(-high, high, shape=(1,), dtype=np.float64)


def _observation_space() -> spaces.Box:
    return spaces.Box(-np.inf, np.inf, shape=(len(OBSERVATION),), dtype=np.float64)


class JumpEnv(gym.Env):
    """``wheelbot/Jump-v0``: one robot, one action per ``dt`` seconds.

    ``params``: a ``wheelbot.Params`` (its ``control_mode`` picks the
    action: 0 torque ``tau_cmd`` within ``±tau_max``, 1 or 2 ``psi_dot_ref``
    within ``±PSI_DOT_MAX`` = 200 rad/s, the fastest the paper commands).
    Actions outside the bounds are clipped to them; a NaN one raises.
    """

    metadata: Dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        params: Optional[Params] = None,
        reward: str = "first-apex",
        dt: float = 0.01,
        t_max: float = 8.0,
        max_landings: int = 1,
    ) -> None:
        self.params, self._figure = _settings(params, reward, dt, t_max, max_landings)
        self.reward_name = reward
        self.dt = float(dt)
        self.t_max = float(t_max)
        self.max_landings = int(max_landings)
        self._box = _action_space(self.params)
        self.action_space = self._box
        self.observation_space = _observation_space()
        self._sim = Sim(self.params, None, self.dt)
        self._row = np.zeros(len(OUTPUTS))
        self._last = 0.0
        self._r2 = 2.0 * self.params.R

    def _figure_now(self) -> float:
        v = self._sim.figures[self._figure]
        return 0.0 if np.isnan(v) else v

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[np.ndarray, Dict[str, Any]]:
        super().reset(seed=seed)
        self._sim.reset()
        self._row[:] = [self._sim.outputs[n] for n in OUTPUTS]
        self._last = 0.0
        return self._row[_COLS].copy(), {}

    def step(self, action: Any) -> Tuple[np.ndarray, float, bool, bool, Dict[str, Any]]:
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (1,):
            raise InputError(f"action: expected shape (1,), got {np.shape(action)}")
        if not np.isfinite(a[0]):
            raise InputError(f"action must be finite, got {a[0]}")
        a = np.clip(a, self._box.low, self._box.high)
        self._sim.step(float(a[0]), self.dt, self._row)
        f = self._figure_now()
        reward = (f - self._last) / self._r2
        self._last = f
        terminated = bool(self._row[_LANDINGS] >= self.max_landings or self._sim.terminated)
        truncated = bool(self._row[_TIME] >= self.t_max - 1e-9 * self.t_max)
        return self._row[_COLS].copy(), float(reward), terminated, truncated, {}


class JumpVectorEnv(VectorEnv):
    """``num_envs`` robots of ``wheelbot/Jump-v0`` stepped together in a
    ``BatchSim`` (rayon threads, the GIL released), with Gymnasium 1.x's
    next-step autoreset: the step after an episode ends resets that robot
    (its action ignored, reward 0, not terminated or truncated). Equal,
    step for step, to ``num_envs`` single ``JumpEnv`` in a
    ``gymnasium.vector.SyncVectorEnv``.

    ``params``: a ``Params`` for all, a list of ``num_envs``, or a dict of
    columns (``{"mu": array of num_envs}``); every robot's ``control_mode``
    must be the same (one action space).
    """

    metadata: Dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int,
        params: Any = None,
        reward: str = "first-apex",
        dt: float = 0.01,
        t_max: float = 8.0,
        max_landings: int = 1,
        threads: Optional[int] = None,
    ) -> None:
        first = params[0] if isinstance(params, (list, tuple)) and params else None
        p0 = first if isinstance(first, Params) else (params if isinstance(params, Params) else None)
        _, self._figure = _settings(p0, reward, dt, t_max, max_landings)
        self.num_envs = int(num_envs)
        self._bs = BatchSim(self.num_envs, params, None, float(dt), threads)
        modes = {self._bs.params(i).control_mode for i in range(self.num_envs)}
        if len({m == 0 for m in modes}) > 1:
            raise InputError("every robot of a JumpVectorEnv needs the same kind of action")
        self.reward_name = reward
        self.dt = float(dt)
        self.t_max = float(t_max)
        self.max_landings = int(max_landings)
        self.single_action_space = _action_space(self._bs.params(0))
        # Per robot: tau_max may differ, the torque bound is each one's.
        if 0 in modes:
            highs = np.array([self._bs.params(i).tau_max for i in range(self.num_envs)])
            self.single_action_space = spaces.Box(
                -highs.max(), highs.max(), shape=(1,), dtype=np.float64
            )
            self._low, self._high = -highs, highs
        else:
            self._low = np.full(self.num_envs, -PSI_DOT_MAX)
            self._high = np.full(self.num_envs, PSI_DOT_MAX)
        self.single_observation_space = _observation_space()
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._r2 = np.array([2.0 * self._bs.params(i).R for i in range(self.num_envs)])
        self._last = np.zeros(self.num_envs)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)

    def _figures(self) -> np.ndarray:
        return np.nan_to_num(self._bs.figures[:, self._figure], nan=0.0)

    def reset(
        self, *, seed: Any = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[np.ndarray, Dict[str, Any]]:
        super().reset(seed=seed)
        obs = self._bs.reset()
        self._last[:] = 0.0
        self._autoreset[:] = False
        return obs[:, _COLS].copy(), {}

    def step(
        self, actions: Any
    ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, Dict[str, Any]]:
        a = np.asarray(actions, dtype=np.float64)
        if a.shape not in ((self.num_envs,), (self.num_envs, 1)):
            raise InputError(
                f"actions: expected shape ({self.num_envs}, 1), got {np.shape(actions)}"
            )
        a = np.clip(a.reshape(self.num_envs), self._low, self._high)
        again = self._autoreset.copy()
        if again.any():
            self._bs.reset(again)
        obs = self._bs.step(a, self.dt, ~again)
        f = self._figures()
        rewards = np.where(again, 0.0, (f - self._last) / self._r2)
        self._last = f
        terminated = (obs[:, _LANDINGS] >= self.max_landings) | self._bs.terminated
        truncated = obs[:, _TIME] >= self.t_max - 1e-9 * self.t_max
        terminated &= ~again
        truncated &= ~again
        self._autoreset = terminated | truncated
        return obs[:, _COLS].copy(), rewards, terminated, truncated, {}
