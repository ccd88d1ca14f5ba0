"""The reference grid experiment in numba: what a user of srl would otherwise write.

Written from docs/method.md §1-§2, not from srl's code: the paper map, tabular Q-learning (alpha 1,
gamma 0.95, epsilon 0.1, Q = 0), -1 per move, -100 for bumping, ties broken at random in training
and by lowest index in evaluation; the `paper` waypoints at f = 1 with the advice-consistent
bootstrap, against plain Q-learning; 150 episodes, the greedy evaluation after every episode,
E_find = first optimal evaluation, E_conv = first episode from which every evaluation is optimal.

Run by scripts/bench-numba.sh:  python benches/numba_grid.py SEEDS PROCESSES
Prints the wall time and the mean E_find / E_conv of each arm (the 1 000-seed reference of tests/fixtures: E_find
18.9 vs 31.1, E_conv 26.4 vs 44.2).
"""
import sys
import time
from multiprocessing import Pool

import numpy as np
from numba import njit

MAP = [
    ".........G",
    "......##..",
    ".###..#...",
    "...#..#.#.",
    "...#....#.",
    "##.####.#.",
    "......#...",
    ".####.###.",
    "....#.....",
    "S...#.....",
]
ROWS, COLS = 10, 10
UP, DOWN, RIGHT, LEFT = 0, 1, 2, 3
OPTIMAL = 22
WAYPOINTS = [(6, 0, RIGHT), (6, 2, UP), (3, 2, LEFT), (3, 0, UP), (0, 0, RIGHT)]


def tables():
    """Next state, reward and terminal flag for every (state, action)."""
    free = np.array([[c != "#" for c in row] for row in MAP])
    nxt = np.zeros((ROWS * COLS, 4), dtype=np.int64)
    rew = np.zeros((ROWS * COLS, 4))
    term = np.zeros((ROWS * COLS, 4), dtype=np.bool_)
    goal = 0 * COLS + 9
    for r in range(ROWS):
        for c in range(COLS):
            s = r * COLS + c
            for a, (dr, dc) in enumerate([(-1, 0), (1, 0), (0, 1), (0, -1)]):
                rr, cc = r + dr, c + dc
                if 0 <= rr < ROWS and 0 <= cc < COLS and free[rr, cc]:
                    nxt[s, a] = rr * COLS + cc
                    rew[s, a] = -1.0
                    term[s, a] = nxt[s, a] == goal
                else:
                    nxt[s, a] = s
                    rew[s, a] = -100.0
    advice = -np.ones(ROWS * COLS, dtype=np.int64)
    for r, c, a in WAYPOINTS:
        advice[r * COLS + c] = a
    return nxt, rew, term, advice


@njit(cache=True)
def evaluate(q, nxt, term, advice, f, start):
    s = start
    for step in range(1, 201):
        a = advice[s] if (f > 0.0 and advice[s] >= 0) else np.argmax(q[s])
        if term[s, a]:
            return step
        s = nxt[s, a]
    return -1


@njit(cache=True)
def train(seed, f, nxt, rew, term, advice, start):
    np.random.seed(seed)
    q = np.zeros((ROWS * COLS, 4))
    alpha, gamma, eps = 1.0, 0.95, 0.1
    e_find, e_conv = -1, -1
    for episode in range(1, 151):
        s = start
        for _ in range(10_000):
            if f > 0.0 and advice[s] >= 0 and np.random.random() < f:
                a = advice[s]
            elif np.random.random() < eps:
                a = np.random.randint(4)
            else:
                best = q[s].max()
                ties = np.nonzero(q[s] == best)[0]
                a = ties[np.random.randint(len(ties))]
            s2, r, t = nxt[s, a], rew[s, a], term[s, a]
            if t:
                target = r
            else:
                if f > 0.0 and advice[s2] >= 0:
                    v = f * q[s2, advice[s2]] + (1.0 - f) * q[s2].max()
                else:
                    v = q[s2].max()
                target = r + gamma * v
            q[s, a] += alpha * (target - q[s, a])
            s = s2
            if t:
                break
        length = evaluate(q, nxt, term, advice, f, start)
        if length == OPTIMAL:
            if e_find < 0:
                e_find = episode
            if e_conv < 0:
                e_conv = episode
        else:
            e_conv = -1
    return e_find, e_conv


def block(args):
    first, count, f = args
    nxt, rew, term, advice = tables()
    start = 9 * COLS + 0
    return [train(first + i, f, nxt, rew, term, advice, start) for i in range(count)]


def main():
    seeds = int(sys.argv[1]) if len(sys.argv) > 1 else 1000
    processes = int(sys.argv[2]) if len(sys.argv) > 2 else 2
    block((0, 2, 1.0))  # compile (cached) outside the timing
    begin = time.perf_counter()
    per = seeds // processes
    jobs = [(i * per, per, f) for f in (0.0, 1.0) for i in range(processes)]
    with Pool(processes) as pool:
        results = pool.map(block, jobs)
    wall = time.perf_counter() - begin
    arms = {0.0: [], 1.0: []}
    for (first, count, f), res in zip(jobs, results):
        arms[f].extend(res)
    print(f"numba: {2 * per * processes} trainings in {wall:.3f} s wall on {processes} processes")
    for f, res in arms.items():
        finds = [e for e, _ in res if e > 0]
        convs = [c for _, c in res if c > 0]
        print(f"  f = {f}: mean E_find {np.mean(finds):.1f}, mean E_conv {np.mean(convs):.1f}")


if __name__ == "__main__":
    main()
