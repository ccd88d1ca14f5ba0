"""Gymnasium environments backed by srl's Rust core.

`srl/CartPoleSwingUp-v0`, `srl/CartPoleBalance-v0` and `srl/GridWorld-v0` are registered on
`import srl`, each with a batched `vector_entry_point`:

    gymnasium.make("srl/CartPoleBalance-v0", friction="barto")
    gymnasium.make_vec("srl/CartPoleSwingUp-v0", num_envs=1024,
                       vectorization_mode="vector_entry_point")

Keyword arguments are the keys of the spec's `[cartpole]` (or `[gridworld]`) table: `friction`,
`integrator`, `max_steps`, `cart_mass`, ..., `boxes` ("default" or "fine"), and the box edges
as `balance={"x": [...], ...}` / `swingup={...}`. Invalid values raise `ValueError` with srl's
own message.
"""

from typing import Any, Optional

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _srl
from ._spec import overrides

def _entropy_seed() -> int:
    """A seed from the operating system's entropy, for an env's first reset without one (as
    Gymnasium's own envs draw theirs): unseeded envs start apart, a seed makes them repeat."""
    return int(np.random.SeedSequence().generate_state(1, dtype=np.uint64)[0])


def _cartpole_space() -> spaces.Box:
    # x and the velocities are bounded only by the physics (the track's end terminates the
    # swing-up, not the balance task's truncation), so unbounded: `np.inf`, which `sample()`
    # draws from a normal distribution (finite bounds of float64's maximum overflowed it);
    # theta is observed wrapped to [-pi, pi).
    high = np.array([np.inf, np.inf, np.pi, np.inf], dtype=np.float64)
    return spaces.Box(low=-high, high=high, dtype=np.float64)


class CartPoleEnv(gymnasium.Env):
    """The friction cart-pole (Florian 2007), three forces (-F, 0, +F).

    Observation: (x, x_dot, theta, theta_dot), theta wrapped to [-pi, pi) and 0 upright.
    `info["box"]` is the tabular state (srl's boxes, balancing boxes first) for tabular agents;
    `info["state"]` is the raw state (theta unwrapped, as the integrator keeps it).
    Rewards and termination follow the task (docs/method.md §3). Episodes are truncated at
    `max_steps` (1 000 swing-up, 10 000 balance). `reset(options={"state": [x, xd, th, thd]})`
    starts from a given state.
    """

    metadata = {"render_modes": []}

    def __init__(self, task: str = "cartpole-swingup", **params: Any):
        self.task = task
        self._core = _srl.CartPoleCore(task, overrides("cartpole", params))
        self.observation_space = _cartpole_space()
        self.action_space = spaces.Discrete(3)
        self.n_boxes = self._core.n_boxes
        self.n_balance_boxes = self._core.n_balance_boxes
        self.max_steps = self._core.max_steps
        self._seeded = False

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        if seed is None and not self._seeded:
            seed = _entropy_seed()
        self._seeded = True
        state = None if options is None else options.get("state")
        if state is not None:
            state = [float(v) for v in state]
        obs, box, raw = self._core.reset(seed, state)
        return np.array(obs, dtype=np.float64), {"box": box, "state": np.array(raw)}

    def step(self, action):
        obs, reward, terminated, truncated, box, raw = self._core.step(int(action))
        info = {"box": box, "state": np.array(raw)}
        return np.array(obs, dtype=np.float64), reward, terminated, truncated, info


class CartPoleSwingUpEnv(CartPoleEnv):
    """Swing-up from hanging: -1 per step outside the upright region, 0 inside, -100 off the
    track (terminal); at most 1 000 steps."""

    def __init__(self, **params: Any):
        super().__init__("cartpole-swingup", **params)


class CartPoleBalanceEnv(CartPoleEnv):
    """Balancing from theta uniform in +-5 deg: -1 and terminal when the pole passes 15 deg or
    the cart leaves the track, else 0; at most 10 000 steps."""

    def __init__(self, **params: Any):
        super().__init__("cartpole-balance", **params)


class GridWorldEnv(gymnasium.Env):
    """The grid world: states are cell indices (row * cols + col), actions 0 up, 1 down,
    2 right, 3 left; -1 per move, -100 for a bump (the agent stays), the episode ends on
    entering G. Keyword arguments are the `[gridworld]` keys: `map` ("paper" or an ASCII block
    of S, G, '.', '#'), `max_steps` (truncation, default 10 000)."""

    metadata = {"render_modes": []}

    def __init__(self, **params: Any):
        self._core = _srl.GridCore(overrides("gridworld", params))
        self.observation_space = spaces.Discrete(self._core.n_states)
        self.action_space = spaces.Discrete(4)
        self.cols = self._core.cols
        self.optimal_length = self._core.optimal_length
        self.map = self._core.map
        self.max_steps = self._core.max_steps

    def _info(self, state: int) -> dict:
        return {"row": state // self.cols, "col": state % self.cols}

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        state = None if options is None else options.get("state")
        s = self._core.reset(None if state is None else int(state))
        return s, self._info(s)

    def step(self, action):
        s, reward, terminated, truncated = self._core.step(int(action))
        return s, reward, terminated, truncated, self._info(s)


class CartPoleVectorEnv(VectorEnv):
    """`num_envs` cart-poles stepped in one call in Rust (optionally on `threads` threads, the
    GIL released). Autoreset is Gymnasium's NEXT_STEP: the step after an episode ends resets
    that env (its action ignored, reward 0). `infos["box"]` holds the box indices."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, task: str = "cartpole-swingup", threads: int = 1, **params: Any):
        self.num_envs = int(num_envs)
        self._core = _srl.CartPoleBatch(task, overrides("cartpole", params), self.num_envs, int(threads))
        self.single_observation_space = _cartpole_space()
        self.single_action_space = spaces.Discrete(3)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.n_boxes = self._core.n_boxes
        self._seeded = False

    def reset(self, *, seed=None, options=None):
        if isinstance(seed, (list, tuple)):
            seed = seed[0]
        if seed is None and not self._seeded:
            # Each env of the batch gets its own stream from this seed.
            seed = _entropy_seed()
        self._seeded = True
        obs, boxes = self._core.reset(seed)
        return obs, {"box": boxes}

    def step(self, actions):
        obs, rewards, terminated, truncated, boxes = self._core.step(np.asarray(actions, dtype=np.int64))
        return obs, rewards, terminated, truncated, {"box": boxes}


class GridWorldVectorEnv(VectorEnv):
    """`num_envs` grid worlds stepped in one call in Rust (NEXT_STEP autoreset)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, threads: int = 1, **params: Any):
        self.num_envs = int(num_envs)
        self._core = _srl.GridBatch(overrides("gridworld", params), self.num_envs, int(threads))
        self.single_observation_space = spaces.Discrete(self._core.n_states)
        self.single_action_space = spaces.Discrete(4)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)

    def reset(self, *, seed=None, options=None):
        return self._core.reset(), {}

    def step(self, actions):
        states, rewards, terminated, truncated = self._core.step(np.asarray(actions, dtype=np.int64))
        return states, rewards, terminated, truncated, {}


def _swingup_vector(num_envs: int, **params: Any) -> CartPoleVectorEnv:
    return CartPoleVectorEnv(num_envs, "cartpole-swingup", **params)


def _balance_vector(num_envs: int, **params: Any) -> CartPoleVectorEnv:
    return CartPoleVectorEnv(num_envs, "cartpole-balance", **params)


IDS = ("srl/CartPoleSwingUp-v0", "srl/CartPoleBalance-v0", "srl/GridWorld-v0")


def register_envs() -> None:
    """Registers srl's environments with Gymnasium (done on `import srl`)."""
    entries = {
        "srl/CartPoleSwingUp-v0": ("srl.envs:CartPoleSwingUpEnv", "srl.envs:_swingup_vector"),
        "srl/CartPoleBalance-v0": ("srl.envs:CartPoleBalanceEnv", "srl.envs:_balance_vector"),
        "srl/GridWorld-v0": ("srl.envs:GridWorldEnv", "srl.envs:GridWorldVectorEnv"),
    }
    for env_id, (entry, vector) in entries.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry, vector_entry_point=vector)
