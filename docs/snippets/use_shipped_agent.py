"""Use a shipped agent (README). Needs the [rl] extra: pip install -e ".[rl]"."""

import agents

# 1. One line: the policy keeps the 8-frame stack and the frozen normalisation of training;
#    make_env builds the plain env it was trained on (scenario="paper", include_action=True).
policy = agents.load("ppo_sign")
env = policy.make_env(episode_seconds=30.0)  # any env keyword overrides, e.g. scenario="sign_flip"
obs, info = env.reset(seed=0)
terminated = truncated = False
while not (terminated or truncated):
    action, _ = policy.predict(obs)
    obs, reward, terminated, truncated, info = env.step(action)
print(f"ppo_sign: {info['t']:.1f} s, top displacement {info['top'].round(2)} m")

# 2. Plain Stable-Baselines3: a real stable_baselines3.PPO with the shipped weights, on the SB3
#    VecEnv of training (VecFrameStack + VecNormalize with the frozen statistics).
model, venv = agents.load_sb3("ppo", episode_seconds=30.0)
obs = venv.reset()
for _ in range(500):  # 500 control periods of 0.06 s: one episode
    action, _ = model.predict(obs, deterministic=True)
    obs, rewards, dones, infos = venv.step(action)
print(f"{type(model).__name__}: episode done {bool(dones[0])}")
