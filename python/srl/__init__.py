"""srl for Python: the friction cart-pole, the grid world and their supervisors as Gymnasium
environments backed by srl's Rust core, batched vector environments, and the sweep engine with
its outputs as DataFrames.

    import gymnasium as gym
    import srl

    env = gym.make("srl/CartPoleBalance-v0")
    lq = srl.LqSupervisor()
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(lq.advice(obs) or 1)

Every transition, reward, box index and piece of advice is computed by the Rust library, the
same code srl's own trainings run; this package holds no physics and no learning rule.
"""

from ._srl import __version__
from .envs import (
    CartPoleBalanceEnv,
    CartPoleEnv,
    CartPoleSwingUpEnv,
    CartPoleVectorEnv,
    GridWorldEnv,
    GridWorldVectorEnv,
    register_envs,
)
from .results import Results, load
from .supervisors import LqSupervisor, WaypointSupervisor
from .sweeps import sweep

__all__ = [
    "CartPoleBalanceEnv",
    "CartPoleEnv",
    "CartPoleSwingUpEnv",
    "CartPoleVectorEnv",
    "GridWorldEnv",
    "GridWorldVectorEnv",
    "LqSupervisor",
    "Results",
    "WaypointSupervisor",
    "__version__",
    "load",
    "register_envs",
    "sweep",
]

register_envs()
