# The deepwater task (issue 34) on ppo_fast.yml's massively parallel recipe: 1024 envs in one
# batched simulator (stack: array), 16-step rollouts, [64, 64] ReLU, 8 frames. Train it on the
# task with the measured limit quantities in the observation:
#   riser-gym train --config agents/configs/ppo_realistic_fast.yml \
#       --scenario nominal~realistic~operating --set observe_limits=True --seed 0 --out runs/realistic/ppo_s0
# No energy shaping: the task's reward is the flex-joint angles, and the tensioned steel riser's
# static energy would turn the potential into a large constant per step.
RiserVessel-v0:
  stack: array
  energy_shaping: 0.0
  n_envs: 1024
  n_timesteps: !!float 1e9
  wall_budget_s: 900
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'gamma': 0.99}"
  frame_stack: 8
  n_steps: 16
  batch_size: 4096
  n_epochs: 4
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 5e-4
  clip_range: 0.2
  target_kl: 0.03
  ent_coef: 0.0
  max_grad_norm: 1.0
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.ReLU, log_std_init=-1.0)"
