"""The supervisors srl's trainings use, as callables for any agent."""

from typing import Any, Optional, Sequence, Tuple, Union

import numpy as np

from . import _srl
from ._spec import overrides

_ACTIONS = ("up", "down", "right", "left")


class LqSupervisor:
    """The LQ controller designed on the linearised cart-pole (docs/method.md §3).

    `advice(obs)` is what srl's LQ supervisor advises: the action (0: -F, 1: 0, 2: +F) nearest
    to u = -K s inside the balancing region (|theta| <= 15 deg), None outside it.
    `command(obs)` is the raw u in newtons. `q_diag` and `r` are the LQ weights (Bryson's rule
    by default); other keyword arguments are `[cartpole]` keys (masses, friction, force, ...).
    """

    def __init__(self, q_diag: Optional[Sequence[float]] = None, r: Optional[float] = None, **cartpole: Any):
        lq = {}
        if q_diag is not None:
            lq["q_diag"] = [float(v) for v in q_diag]
        if r is not None:
            lq["r"] = float(r)
        self._core = _srl.LqCore(overrides("lq", lq) + overrides("cartpole", cartpole))
        self.k = np.array(self._core.k)

    @staticmethod
    def _state(obs) -> list:
        return [float(v) for v in np.asarray(obs, dtype=np.float64).reshape(4)]

    def command(self, obs) -> float:
        return self._core.command(self._state(obs))

    def advice(self, obs) -> Optional[int]:
        return self._core.advice(self._state(obs))

    __call__ = advice


class WaypointSupervisor:
    """Waypoint advice for the grid world: `advice(state)` is the advised action (0 up, 1 down,
    2 right, 3 left) at a waypoint, None elsewhere.

    `waypoints` is a set name ("paper" on the paper map) or a list of (row, col, action) with
    the action as a name or an index; `map` is the `[gridworld]` map.
    """

    def __init__(self, waypoints: Union[str, Sequence[Tuple[int, int, Union[str, int]]]] = "paper", map: str = "paper"):
        sets = overrides("gridworld", {"map": map})
        if isinstance(waypoints, str):
            sets += overrides("gridworld", {"waypoints": waypoints})
        else:
            advice = [[int(r), int(c), a if isinstance(a, str) else _ACTIONS[int(a)]] for r, c, a in waypoints]
            sets += overrides("waypoints.python", {"advice": advice})
            sets += overrides("gridworld", {"waypoints": "python"})
        self._core = _srl.WaypointCore(sets)

    def advice(self, state: int) -> Optional[int]:
        return self._core.advice(int(state))

    __call__ = advice

    def advised(self) -> dict:
        """Every advised state and its action."""
        return dict(self._core.advised())
