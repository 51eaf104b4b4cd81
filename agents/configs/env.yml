# Env keyword arguments used to train the shipped models (gym.make("RiserVessel-v0", **env_kwargs)).
# include_action appends the last action to the observation; with frame stacking the policy can
# infer the (unknown, random-sign) control direction from its own commands and their effect.
env_kwargs:
  scenario: paper
  include_action: true
# Training-only settings (not env kwargs). energy_shaping: potential-based shaping coefficient
# (agents.policy.vec_env.EnergyShaping); the monitor, the evaluations and the benchmark use the
# env's own reward.
training:
  energy_shaping: 20.0
