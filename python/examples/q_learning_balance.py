"""Your own agent in srl's world: plain-Python tabular Q-learning on srl/CartPoleBalance-v0,
with and without srl's LQ supervisor, over five seeds (about 20 s).

The environment (friction cart-pole, three forces, srl's boxes in info["box"]) and the
supervisor's advice come from srl's Rust core; the learning rule below is the user's, written
in Python. Supervision works as in srl's explore mode: on an exploration step near upright the
agent takes the LQ's advice instead of a random action.

    python python/examples/q_learning_balance.py
"""

import gymnasium as gym
import numpy as np

import srl

EPISODES, MAX_STEPS, SEEDS = 300, 1000, 5
ALPHA, GAMMA, EPSILON = 0.2, 0.95, 0.1


def train(seed: int, supervisor) -> list:
    env = gym.make("srl/CartPoleBalance-v0", max_steps=MAX_STEPS).unwrapped
    rng = np.random.default_rng(seed)
    q = np.zeros((env.n_boxes, 3))
    lengths = []
    obs, info = env.reset(seed=seed)
    for _ in range(EPISODES):
        obs, info = env.reset()
        s, steps, done = info["box"], 0, False
        while not done:
            if rng.random() < EPSILON:
                advice = supervisor.advice(obs) if supervisor else None
                a = advice if advice is not None else int(rng.integers(3))
            else:
                best = np.flatnonzero(q[s] == q[s].max())
                a = int(rng.choice(best))
            obs, r, terminated, truncated, info = env.step(a)
            s2 = info["box"]
            target = r if terminated else r + GAMMA * q[s2].max()
            q[s, a] += ALPHA * (target - q[s, a])
            s, steps, done = s2, steps + 1, terminated or truncated
        lengths.append(steps)
    return lengths


def main() -> None:
    lq = srl.LqSupervisor()
    for name, supervisor in [("unsupervised", None), ("LQ-supervised", lq)]:
        runs = [train(seed, supervisor) for seed in range(SEEDS)]
        last = [np.mean(r[-20:]) for r in runs]
        first = [next((i + 1 for i, n in enumerate(r) if n >= MAX_STEPS), None) for r in runs]
        print(f"{name:14} mean steps balanced over the last 20 episodes: "
              f"{np.mean(last):7.1f} (per seed {', '.join(f'{x:.0f}' for x in last)}); "
              f"first full {MAX_STEPS}-step episode: {first}")


if __name__ == "__main__":
    main()
