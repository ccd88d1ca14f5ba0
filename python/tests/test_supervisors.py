"""The supervisors against independent facts: the LQ gain computed with scipy outside srl
(tests/data/lq_default.json), and the paper's waypoints as docs/method.md §2 lists them."""

import json
from pathlib import Path

import numpy as np

import srl

DATA = Path(__file__).parent / "data"


def _reference_advice(k, state):
    x, xd, th, thd = state
    th = (th + np.pi) % (2 * np.pi) - np.pi
    if abs(th) > np.radians(15):
        return None
    u = -(k[0] * x + k[1] * xd + k[2] * th + k[3] * thd)
    return 2 if u > 5 else 0 if u < -5 else 1


def test_lq_advice_is_the_nearest_action_to_the_reference_controller():
    k = np.array(json.loads((DATA / "lq_default.json").read_text())["K"]).reshape(4)
    lq = srl.LqSupervisor()
    np.testing.assert_allclose(lq.k, k, rtol=1e-8)
    rng = np.random.default_rng(2026)
    states = np.column_stack([
        rng.uniform(-2, 2, 400), rng.uniform(-3, 3, 400),
        rng.uniform(-0.5, 0.5, 400), rng.uniform(-3, 3, 400),
    ])
    advised = 0
    for s in states:
        u = -(k @ np.array([s[0], s[1], (s[2] + np.pi) % (2 * np.pi) - np.pi, s[3]]))
        if abs(abs(u) - 5) < 1e-6 or abs(abs(s[2]) - np.radians(15)) < 1e-9:
            continue  # too close to a threshold for a tolerance-free comparison
        assert lq.advice(s) == _reference_advice(k, s), s
        assert abs(lq.command(s) - u) <= 1e-7 * max(1.0, abs(u))
        advised += lq.advice(s) is not None
    assert 150 < advised < 400  # both inside and outside the region were tried


def test_lq_weights_change_the_gain_and_bad_ones_are_refused():
    soft = srl.LqSupervisor(q_diag=[1.0, 1.0, 1.0, 1.0], r=1.0)
    assert not np.allclose(soft.k, srl.LqSupervisor().k)
    try:
        srl.LqSupervisor(r=-1.0)
    except ValueError as e:
        assert "r" in str(e)
    else:
        raise AssertionError("a negative r was accepted")


def test_the_paper_waypoints_are_the_turning_cells_of_an_optimal_path():
    w = srl.WaypointSupervisor()
    # (row, col, action): (6,0) right, (6,2) up, (3,2) left, (3,0) up, (0,0) right; 10 columns.
    assert w.advised() == {60: 2, 62: 0, 32: 3, 30: 0, 0: 2}
    assert w.advice(61) is None


def test_custom_waypoints_on_a_custom_map():
    grid = "S..\n.#.\n..G"
    w = srl.WaypointSupervisor([(0, 0, "right"), (0, 2, 1)], map=grid)
    assert w.advised() == {0: 2, 2: 1}
    env = srl.GridWorldEnv(map=grid)
    assert env.observation_space.n == 9 and env.optimal_length == 4
