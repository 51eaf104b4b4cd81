"""Train your own agent and compare it with the Nussbaum law (README). Needs the [rl] extra.

Two PPO updates on the batched env: far too short to control the riser (the shipped `ppo` had
300 s and does not either), long enough to show the route from training to the table.
"""

from stable_baselines3 import PPO

import agents
from agents.policy.vec_env import RiserSB3VecEnv

# 16 envs in one numba call, with the benchmark's observation: 12 boundary values + the last action
venv = RiserSB3VecEnv(num_envs=16, scenario="paper", include_action=True)
model = PPO("MlpPolicy", venv, n_steps=128, batch_size=512, seed=0)
model.learn(total_timesteps=2 * 16 * 128)  # 2 updates; a real run: millions of steps

# your PPO, labelled "PPO (yours)", beside no control, AdaptiveFTC and the shipped PPO
compare = ("zero", "ftc", "ppo")
res = agents.evaluate(model, scenarios=["paper"], seeds=2, episode_seconds=60, compare=compare)
print(res.markdown)
