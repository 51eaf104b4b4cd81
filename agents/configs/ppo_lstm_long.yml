# agents/configs/ppo_lstm_slow.yml over 8e6 steps (not 4e6), so that its learning rate anneals
# from 1e-4 to 0 over twice the steps; tests/test_learned_recipes.py checks the rest is
# ppo_lstm_slow.yml's.
RiserVessel-v0:
  n_envs: 16
  n_timesteps: !!float 8e6
  policy: 'MlpLstmPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'gamma': 0.99}"
  frame_stack: 1
  n_steps: 256
  batch_size: 2048
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_1e-4
  clip_range: 0.2
  target_kl: 0.01
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[128], vf=[128]), lstm_hidden_size=128, enable_critic_lstm=True, log_std_init=-1.0)"
