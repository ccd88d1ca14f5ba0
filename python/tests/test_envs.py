"""srl's Gymnasium environments: the API, the trajectories against srl's own rollout and an
independent numpy reference, and batched stepping against one env at a time."""

import csv
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import srl

DATA = Path(__file__).parent / "data"


@pytest.mark.parametrize("env_id", ["srl/CartPoleSwingUp-v0", "srl/CartPoleBalance-v0", "srl/GridWorld-v0"])
def test_every_registered_env_passes_gymnasiums_checker(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("env_id", ["srl/CartPoleSwingUp-v0", "srl/CartPoleBalance-v0", "srl/GridWorld-v0"])
def test_every_space_samples_what_it_contains(env_id):
    # Bounds of float64's maximum made Box.sample() overflow (high - low); unbounded is inf.
    env = gym.make(env_id)
    envs = gym.make_vec(env_id, num_envs=4, vectorization_mode="vector_entry_point")
    for space in (env.observation_space, env.action_space, envs.observation_space, envs.action_space):
        space.seed(5)
        for _ in range(100):
            x = space.sample()
            assert space.contains(x)
            assert np.all(np.isfinite(x))
    obs, _ = env.reset(seed=1)
    assert env.observation_space.contains(obs)
    batch, _ = envs.reset(seed=1)
    assert envs.observation_space.contains(batch)


@pytest.mark.parametrize("env_id", ["srl/CartPoleSwingUp-v0", "srl/CartPoleBalance-v0", "srl/GridWorld-v0"])
def test_make_vec_returns_the_batched_env(env_id):
    envs = gym.make_vec(env_id, num_envs=8, vectorization_mode="vector_entry_point")
    assert isinstance(envs, (srl.CartPoleVectorEnv, srl.GridWorldVectorEnv))
    obs, _ = envs.reset(seed=3)
    assert obs.shape[0] == 8
    obs, rewards, terminated, truncated, _ = envs.step(envs.action_space.sample())
    assert obs.shape[0] == rewards.shape[0] == terminated.shape[0] == truncated.shape[0] == 8


def _forces():
    return [float(line) for line in (DATA / "forces.txt").read_text().splitlines() if line and not line.startswith("#")]


def _rollout_rows(*args):
    out = subprocess.run(
        [sys.executable, "-m", "srl", "rollout", *args],
        check=True, capture_output=True, text=True,
    ).stdout
    return list(csv.DictReader(out.splitlines()))


def test_the_trajectory_is_srl_sweep_rollouts_bit_for_bit():
    forces = _forces()
    hanging = [0.0, 0.0, float(np.pi), 0.0]
    rows = _rollout_rows(
        "--controller", "open-loop", "--forces", str(DATA / "forces.txt"),
        "--init", "0,0,3.141592653589793,0", "--steps", "500",
    )
    env = srl.CartPoleSwingUpEnv(track_limit=1e9)  # no termination: the rollout does not stop
    _, info = env.reset(options={"state": hanging})
    states = [info["state"]]
    for f in forces:
        _, _, terminated, _, info = env.step({-10.0: 0, 0.0: 1, 10.0: 2}[f])
        assert not terminated
        states.append(info["state"])
    assert len(rows) == len(states) == 501
    for row, s in zip(rows, states):
        expected = [float(row[k]) for k in ("x", "x_dot", "theta", "theta_dot")]
        assert list(s) == expected, row["step"]  # exact: the same floats


def test_the_trajectory_matches_the_independent_numpy_reference():
    with open(DATA / "open_loop_hanging.csv") as f:
        reference = list(csv.DictReader(f))
    env = srl.CartPoleSwingUpEnv(track_limit=1e9)
    _, info = env.reset(options={"state": [0.0, 0.0, float(np.pi), 0.0]})
    for row in reference[1:]:
        force = float(reference[int(row["step"]) - 1]["force"])
        _, _, _, _, info = env.step({-10.0: 0, 0.0: 1, 10.0: 2}[force])
        expected = np.array([float(row[k]) for k in ("x", "x_dot", "theta", "theta_dot")])
        np.testing.assert_allclose(info["state"], expected, rtol=0, atol=1e-10)


def test_rewards_and_termination_follow_the_tasks():
    swing = srl.CartPoleSwingUpEnv()
    obs, info = swing.reset()
    assert obs[2] == pytest.approx(-np.pi)  # hanging, observed wrapped to [-pi, pi)
    _, reward, terminated, truncated, _ = swing.step(1)
    assert (reward, terminated, truncated) == (-1.0, False, False)
    balance = srl.CartPoleBalanceEnv()
    obs, _ = balance.reset(seed=5)
    first = obs.copy()
    assert abs(obs[2]) <= np.radians(5)
    steps, reward, terminated = 0, 0.0, False
    while not terminated:  # pushing one way topples the pole
        _, reward, terminated, truncated, _ = balance.step(2)
        steps += 1
        assert not truncated
    assert reward == -1.0 and steps < 200
    # The same seed gives the same start; another seed another.
    assert np.array_equal(balance.reset(seed=5)[0], first)
    assert not np.array_equal(balance.reset(seed=6)[0], first)


def test_unseeded_envs_start_apart_and_a_seed_repeats():
    # As Gymnasium's CartPole: the first reset without a seed draws one from OS entropy.
    starts = [gym.make("srl/CartPoleBalance-v0").reset()[0] for _ in range(4)]
    assert len({tuple(s) for s in starts}) == 4
    batch = gym.make_vec("srl/CartPoleBalance-v0", num_envs=64, vectorization_mode="vector_entry_point")
    obs, _ = batch.reset()
    assert len({tuple(o) for o in obs}) == 64
    assert np.array_equal(batch.reset(seed=9)[0], batch.reset(seed=9)[0])
    env = gym.make("srl/CartPoleBalance-v0")
    first = env.reset(seed=3)[0]
    env.reset()  # later unseeded resets continue the stream
    assert np.array_equal(env.reset(seed=3)[0], first)


def test_episodes_are_truncated_at_max_steps():
    env = srl.CartPoleSwingUpEnv(max_steps=7)
    env.reset()
    out = [env.step(1) for _ in range(7)]
    assert [o[3] for o in out] == [False] * 6 + [True]


def test_the_box_index_is_srls_discretisation():
    env = srl.CartPoleBalanceEnv()
    assert env.n_boxes == 270 + 12705 and env.n_balance_boxes == 270
    fine = srl.CartPoleBalanceEnv(boxes="fine")
    assert fine.n_balance_boxes == 630
    _, info = env.reset(options={"state": [0.0, 0.0, 0.0, 0.0]})
    assert 0 <= info["box"] < 270


def test_bad_parameters_are_refused_with_srls_message():
    with pytest.raises(ValueError, match="friction"):
        srl.CartPoleEnv(friction="sticky")
    with pytest.raises(ValueError, match="cart_mass"):
        srl.CartPoleEnv(cart_mass=-1.0)
    with pytest.raises(ValueError, match="max_stepz|did you mean"):
        srl.GridWorldEnv(max_stepz=5)


def test_the_grid_world_moves_bumps_and_ends_at_the_goal():
    env = srl.GridWorldEnv()
    s, info = env.reset()
    assert (info["row"], info["col"]) == (9, 0)  # S of the paper map
    s2, reward, terminated, _, _ = env.step(1)  # down: off the map
    assert (s2, reward, terminated) == (s, -100.0, False)
    s3, reward, _, _, info = env.step(0)  # up: a free cell
    assert reward == -1.0 and (info["row"], info["col"]) == (8, 0)
    _, info = env.reset(options={"state": 8})  # (0, 8), next to G at (0, 9)
    _, reward, terminated, _, info = env.step(2)
    assert (reward, terminated, info["col"]) == (-1.0, True, 9)
    assert env.optimal_length == 22


def test_a_batch_steps_exactly_like_single_envs():
    n, steps = 16, 400
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 3, size=(steps, n))
    for task in ("cartpole-balance", "cartpole-swingup"):
        batch = srl.CartPoleVectorEnv(n, task, threads=2)
        obs, _ = batch.reset(seed=11)
        singles = [srl.CartPoleEnv(task) for _ in range(n)]
        # Swing-up starts hanging (raw θ = π, observed as −π); a balance start is observed as it
        # is (|θ| ≤ 5°), so the singles can start from the batch's observations.
        def start(i, e):
            if task == "cartpole-swingup":
                return e.reset()[0]
            return e.reset(options={"state": list(obs[i])})[0]

        single_obs = np.array([start(i, e) for i, e in enumerate(singles)])
        np.testing.assert_array_equal(obs, single_obs)
        done = np.zeros(n, dtype=bool)
        for k in range(steps):
            obs, rewards, terminated, truncated, _ = batch.step(actions[k])
            for i, e in enumerate(singles):
                if done[i]:
                    continue  # the batch resets it at this step (NEXT_STEP autoreset)
                o, r, te, tr, _ = e.step(int(actions[k, i]))
                np.testing.assert_array_equal(o, obs[i])
                assert (r, te, tr) == (rewards[i], terminated[i], truncated[i])
            done |= terminated | truncated
