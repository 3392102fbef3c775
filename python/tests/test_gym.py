"""wheelbot/Jump-v0 passes Gymnasium's checker, reproduces with a seed,
and its native vector environment equals single environments step for
step (Gymnasium 1.x next-step autoreset, as SyncVectorEnv does it)."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import SyncVectorEnv

import wheelbot
from wheelbot.envs import OBSERVATION, JumpEnv, JumpVectorEnv


def test_registered_and_passes_check_env():
    env = gym.make("wheelbot/Jump-v0")
    check_env(env.unwrapped, skip_render_check=True)
    assert env.action_space.shape == (1,) and env.action_space.high[0] == wheelbot.PSI_DOT_MAX
    assert env.observation_space.shape == (len(OBSERVATION),)
    torque = JumpEnv(wheelbot.Params(control_mode=0))
    assert torque.action_space.high[0] == wheelbot.Params().tau_max
    check_env(torque, skip_render_check=True)


def rollout(env, seed, n=400):
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    out = [obs]
    rewards = []
    for _ in range(n):
        obs, r, term, trunc, _ = env.step(env.action_space.sample())
        out.append(obs)
        rewards.append(r)
        if term or trunc:
            break
    return np.array(out), np.array(rewards)


def test_random_policy_and_seeded_reset_reproduce_exactly():
    env = gym.make("wheelbot/Jump-v0")
    a = rollout(env, 3)
    b = rollout(env, 3)
    c = rollout(env, 4)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.array_equal(a[0][1:10], c[0][1:10])


def test_a_jump_is_rewarded_by_its_apex_and_ends_at_the_landing():
    env = JumpEnv(reward="first-apex")
    env.reset()
    total, t, done = 0.0, 0, False
    while not done:
        a = -0.02 * t if t < 500 else (-40.0 if t < 520 else 200.0)
        obs, r, term, trunc, _ = env.step(np.array([a]))
        total += r
        t += 1
        done = term or trunc
    assert term and not trunc
    # The return is the first flight's apex in body lengths (the Sim's
    # located apex), and the hoop was that high.
    apex = env._sim.figures[0]
    assert total == pytest.approx(apex / (2 * 0.076), rel=1e-12)
    assert 0.05 < total < 1.0


@pytest.mark.parametrize("reward", ["first-apex", "max-apex", "distance"])
def test_vector_env_equals_single_envs(reward):
    n = 5
    ps = [wheelbot.Params(mu=m) for m in np.linspace(0.3, 1.0, n)]
    kw = dict(reward=reward, dt=0.02, t_max=7.0, max_landings=2)
    vec = JumpVectorEnv(n, ps, **kw)
    ref = SyncVectorEnv([lambda p=p: JumpEnv(p, **kw) for p in ps])
    o1, _ = vec.reset(seed=1)
    o2, _ = ref.reset(seed=1)
    assert np.array_equal(o1, o2)
    rng = np.random.default_rng(0)
    ends = 0
    for k in range(900):
        base = -0.04 * (k % 360) if (k % 360) < 250 else 200.0
        a = np.clip(base + rng.normal(0, 20, (n, 1)), -200, 200)
        s1 = vec.step(a)
        s2 = ref.step(a)
        for x, y in zip(s1[:4], s2[:4]):
            assert np.array_equal(x, y), k
        ends += int(s1[2].sum() + s1[3].sum())
    assert ends > n  # episodes ended and were reset on the way
