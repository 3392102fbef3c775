"""A Gymnasium loop on wheelbot/Jump-v0 and its native vector environment.

    python examples/python/gym_random.py
"""

import gymnasium as gym
import numpy as np

import wheelbot  # registers wheelbot/Jump-v0

env = gym.make("wheelbot/Jump-v0", reward="max-apex", max_landings=3)
obs, info = env.reset(seed=0)
env.action_space.seed(0)
ret, steps = 0.0, 0
while True:
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    ret += float(reward)
    steps += 1
    if terminated or truncated:
        break
print(f"random policy: return {ret:.3f} body lengths in {steps} steps "
      f"({'terminated' if terminated else 'truncated'} at t = {obs[-1]:.2f} s)")

# 256 robots in one BatchSim, next-step autoreset.
envs = gym.make_vec("wheelbot/Jump-v0", num_envs=256, vectorization_mode="vector_entry_point")
obs, info = envs.reset(seed=0)
envs.action_space.seed(0)
returns = np.zeros(256)
for _ in range(400):
    obs, rewards, terminated, truncated, info = envs.step(envs.action_space.sample())
    returns += rewards
print(f"vector env: 256 x 400 steps, mean return {returns.mean():.3f} body lengths")
