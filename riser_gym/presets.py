"""Parameter presets beyond the paper's values, derived from primary quantities.

:func:`realistic` is a steel riser of the paper's 0.5 m diameter (docs/MODEL.md, "Realistic
preset", gives each number's derivation and source); the scenario modifier ``~realistic``
applies it (``gym.make("RiserVessel-v0", scenario="paper~realistic")``).
"""

from __future__ import annotations

import math

#: primary quantities of the realistic preset [SI]
STEEL = {
    "D": 0.5,  # outer diameter [m] (the paper's)
    "wall": 0.025,  # wall thickness [m]
    "E": 2.07e11,  # Young's modulus of steel [Pa]
    "rho_steel": 7850.0,  # density of steel [kg/m^3]
    "rho_water": 1024.0,  # sea water density [kg/m^3] (the paper's rho_s)
    "g": 9.81,  # gravity [m/s^2]
    "top_tension_factor": 1.3,  # top tension / total submerged weight
    "l": 1000.0,  # length [m] (the paper's)
}

#: episode length of the realistic preset [s]: four periods of its slowest motion, the vessel's
#: sway under station keeping (dp_period 100 s; 2 pi sqrt((M + m l / 3) / (K_p + k_riser)) = 100.6 s)
REALISTIC_EPISODE_SECONDS = 400.0

#: station keeping of the realistic preset (docs/MODEL.md, "Station keeping")
STATION_KEEPING = {
    "dp_period": 100.0,  # natural period of the DP loop [s]
    "dp_damping": 0.7,  # damping ratio [-]
    "dp_lag": 5.0,  # thruster time constant [s]
    "dp_force_max": 8.0e5,  # thrust per direction (f, g) [N]
}


def realistic(q: dict = STEEL, station: dict = STATION_KEEPING) -> dict:
    """Parameter overrides of a flooded steel pipe (sea water inside and out) under a top tension of
    ``top_tension_factor`` times its submerged weight; Morison loads, the exact stretch energy and
    the vessel's station keeping (``station``)."""
    D, d = q["D"], q["D"] - 2.0 * q["wall"]
    area = math.pi / 4.0 * (D**2 - d**2)  # steel cross-section [m^2]
    inertia = math.pi / 64.0 * (D**4 - d**4)  # second moment of area [m^4]
    w_s = (q["rho_steel"] - q["rho_water"]) * q["g"] * area  # flooded: the contents' weight is buoyed
    return {
        "EA": q["E"] * area,
        "EI": q["E"] * inertia,
        "m": q["rho_steel"] * area + q["rho_water"] * math.pi / 4.0 * d**2,  # pipe + contents
        "w_s": w_s,
        "T": q["top_tension_factor"] * w_s * q["l"],
        "l": q["l"],
        "D": D,
        "rho_s": q["rho_water"],
        "C_a": 1.0,
        "strain": "exact",
        "hydro": "morison",
        "E": q["E"],
        "shedding": "consistent",
        "limits": True,
        **station,
    }


#: the current cases of the deepwater task (scenario modifiers ``~operating`` and ``~stress``):
#: a uniform 0.8 m/s current (an operating case), and a surface-intensified 1.8 m/s one (a
#: Loop-Current-like stress case), both at 30 deg from f towards g, with a slow fluctuation
CURRENT_CASES = {
    "operating": {"current": "uniform", "U_bar": 0.8, "U_amp": 0.1, "current_heading": 30.0},
    "stress": {"current": "surface", "U_bar": 1.8, "U_amp": 0.2, "current_heading": 30.0},
}
