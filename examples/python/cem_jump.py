"""Search a jump: the cross-entropy method over a 6-knot psi_dot reference,
each generation's candidates stepped together in one wheelbot.BatchSim.

A candidate is the pendulum speed reference psi_dot_ref(t) (rad/s, within
the paper's +-200 rad/s) linear between 6 knots over the first 3 s (the
last knot held), set every 10 ms; its score is the highest apex of the hoop
centre within 4 s, in body lengths (the hoop's diameter, 0.152 m). The
paper's vertical jump (-2t, a -40 rad/s pre-swing, then 200 rad/s) reaches
about 2.6 body lengths in its whole 8 s run. A few seconds:

    python examples/python/cem_jump.py
"""

import time

import numpy as np

import wheelbot

KNOTS, HORIZON, T_MAX, DT = 6, 3.0, 4.0, 0.01
POP, ELITE, GENERATIONS = 64, 8, 10
LIMIT = wheelbot.PSI_DOT_MAX


def scores(knots: np.ndarray, params: wheelbot.Params) -> np.ndarray:
    """The highest apex (body lengths) of each row of knot values."""
    bs = wheelbot.BatchSim(len(knots), params, dt=DT)
    t_knots = np.linspace(0.0, HORIZON, KNOTS)
    for k in range(int(round(T_MAX / DT))):
        t = k * DT
        # Every candidate's reference at t, at once.
        i = min(int(t / (HORIZON / (KNOTS - 1))), KNOTS - 2)
        w = np.clip((t - t_knots[i]) / (t_knots[i + 1] - t_knots[i]), 0.0, 1.0)
        bs.step((1 - w) * knots[:, i] + w * knots[:, i + 1])
    return np.nan_to_num(bs.figures[:, 1], nan=0.0) / (2 * params.R)


def main() -> None:
    params = wheelbot.Params()
    paper = wheelbot.simulate(params, reference="vertical-jump").summary["max_apex_body_lengths"]
    rng = np.random.default_rng(0)
    mean, std = np.zeros(KNOTS), np.full(KNOTS, LIMIT / 2)
    best, best_score = mean, -np.inf
    t0 = time.perf_counter()
    for g in range(GENERATIONS):
        cand = np.clip(mean + std * rng.standard_normal((POP, KNOTS)), -LIMIT, LIMIT)
        s = scores(cand, params)
        elite = cand[np.argsort(s)[-ELITE:]]
        mean, std = elite.mean(axis=0), elite.std(axis=0) + 1.0
        if s.max() > best_score:
            best, best_score = cand[s.argmax()], s.max()
        print(f"generation {g + 1:2d}: best {s.max():.3f} BL, elite mean {np.sort(s)[-ELITE:].mean():.3f} BL")
    wall = time.perf_counter() - t0
    print(f"best knots (rad/s): {np.round(best, 1).tolist()}")
    print(f"highest apex in {T_MAX:.0f} s: {best_score:.3f} body lengths; the paper's vertical jump "
          f"in 8 s: {paper:.3f} ({best_score / paper:.2f}x); {GENERATIONS * POP} rollouts, "
          f"{GENERATIONS * POP * T_MAX / DT:.0f} steps in {wall:.1f} s")
    assert best_score > paper, "the search did not beat the paper's profile"


if __name__ == "__main__":
    main()
