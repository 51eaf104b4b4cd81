# sb3-contrib RecurrentPPO (policy MlpLstmPolicy): the memory is an LSTM, so no frame stack.
# rl-zoo3 hyperparameter format plus riser-gym's wall_budget_s (seconds of training: the
# common wall-clock budget of docs/learned-baselines.md; n_timesteps is only an upper bound).
# Env settings are in agents/configs/env.yml.
RiserVessel-v0:
  n_envs: 16
  n_timesteps: !!float 1e9
  wall_budget_s: 300
  policy: 'MlpLstmPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'gamma': 0.99}"
  frame_stack: 1
  n_steps: 256
  batch_size: 2048
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  target_kl: 0.03
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[128], vf=[128]), lstm_hidden_size=128, enable_critic_lstm=True, log_std_init=-1.0)"
