"""Steps per second: Gymnasium's CartPole-v1 stepped one env at a time from Python, against
srl's batched cart-pole (`srl/CartPoleSwingUp-v0` through `make_vec`) at N = 1 024, against the
same Rust loop without Python (`srl._srl.rust_batch_rate`).

    python python/benchmarks/bench_vector.py [--seconds 2] [--num-envs 1024] [--threads 1]

Targets (issue 13): the batched env at least 50x Gymnasium's single-env rate, and within 3x of
srl's own Rust step.
"""

import argparse
import time

import gymnasium as gym
import numpy as np

import srl


def gymnasium_single(seconds: float) -> float:
    env = gym.make("CartPole-v1")
    env.reset(seed=0)
    actions = np.random.default_rng(0).integers(0, 2, size=1_000_000).tolist()
    steps, started = 0, time.perf_counter()
    while time.perf_counter() - started < seconds:
        for a in actions[steps % 900_000 : steps % 900_000 + 10_000]:
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()
        steps += 10_000
    return steps / (time.perf_counter() - started)


def srl_single(seconds: float) -> float:
    env = gym.make("srl/CartPoleSwingUp-v0").unwrapped
    env.reset(seed=0)
    steps, started = 0, time.perf_counter()
    while time.perf_counter() - started < seconds:
        for k in range(10_000):
            _, _, terminated, truncated, _ = env.step(k % 3)
            if terminated or truncated:
                env.reset()
        steps += 10_000
    return steps / (time.perf_counter() - started)


def srl_batched(seconds: float, n: int, threads: int) -> float:
    envs = gym.make_vec("srl/CartPoleSwingUp-v0", num_envs=n, vectorization_mode="vector_entry_point", threads=threads)
    envs.reset(seed=0)
    actions = np.random.default_rng(0).integers(0, 3, size=(64, n))
    calls, started = 0, time.perf_counter()
    while time.perf_counter() - started < seconds:
        envs.step(actions[calls % 64])
        calls += 1
    return calls * n / (time.perf_counter() - started)


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--seconds", type=float, default=2.0)
    p.add_argument("--num-envs", type=int, default=1024)
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args()
    gym_rate = gymnasium_single(args.seconds)
    single = srl_single(args.seconds)
    batched = srl_batched(args.seconds, args.num_envs, args.threads)
    rust = srl._srl.rust_batch_rate("cartpole-swingup", [], args.num_envs, max(1, int(2e7 / args.num_envs)))
    print(f"{'what':58} {'steps/s':>12} {'ns/step':>9}")
    for name, rate in [
        ("gymnasium CartPole-v1, one env from Python", gym_rate),
        ("srl/CartPoleSwingUp-v0, one env from Python", single),
        (f"srl batched, N = {args.num_envs}, {args.threads} thread(s)", batched),
        (f"srl's Rust loop alone, N = {args.num_envs}, 1 thread", rust),
    ]:
        print(f"{name:58} {rate:12.0f} {1e9 / rate:9.1f}")
    print(f"batched / gymnasium single: {batched / gym_rate:.1f}x (target >= 50x)")
    print(f"Rust alone / batched:       {rust / batched:.2f}x (target <= 3x)")


if __name__ == "__main__":
    main()
