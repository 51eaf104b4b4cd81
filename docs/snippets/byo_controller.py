"""Bring your own controller: a saturated boundary damper with a guessed control direction.

riser-gym benchmark --controllers docs.snippets.byo_controller:make_policy,zero,ftc --seeds 2
riser-gym simulate --controller docs.snippets.byo_controller:make_policy
agents.evaluate(make_policy, scenarios=["paper"], seeds=2, compare=("zero", "ftc"))
"""

import numpy as np


class SaturatedDamper:
    name = "saturated damper (example)"  # its label in the summary

    def __init__(self, plant, k=1e7, beta=4.9e-4, sign=(1.0, 1.0, 1.0)):
        self.plant, self.k, self.beta = plant, k, beta
        self.sign = np.asarray(sign)  # guess of the unknown direction omega

    def reset(self):  # a new episode (stateless here)
        pass

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        x, slope, v = self.plant.measurements(obs)  # top displacement, slope, velocity: (n, 3)
        s = v + self.beta * self.plant.l * slope  # damp the top velocity and slope
        u_M = np.asarray(self.plant.u_M)
        u = u_M * np.tanh(-self.sign * self.k * s / u_M)  # newtons, saturated at u_M
        a = (u / np.asarray(self.plant.action_scale)).astype(np.float32)
        return (a[0] if np.ndim(obs) == 1 else a), state


def make_policy(plant):  # a factory: PlantInfo -> controller
    return SaturatedDamper(plant)
