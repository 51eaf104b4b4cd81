"""Column layout of the packed per-env arrays the numba kernel works on.

Each env b owns one row of three arrays, so one kernel call takes few arguments:

* ``P[b]`` (float64, ``N_PARAM``): parameters: physics, loads, task, actuators, fault schedules;
* ``S[b]`` (float64, ``11 (N + 1) + N_INFO``): state x, v, F (each 3 x (N + 1)), the cached
  nodal loads G (2 x (N + 1): transverse, axial, at time ``info[I_LOADT]``), then the info block;
* ``obs[b]`` (float32): the scaled observation.
"""

# ---- P: physics
P_L, P_M_LIN, P_M_VES, P_T, P_EI, P_EA, P_C, P_DZ, P_DT_CTRL, P_CFL, P_DIV = range(11)
# ---- P: loads
_L = 11
(L_RHO, L_CD, L_CL, L_D, L_UBAR, L_UAMP, L_OMC, L_ST, L_AD, L_ALPHA, L_BETA, L_THFG0, L_THFG1,
 L_THFGW, L_THH0, L_THH1, L_THHW, L_DIST, L_VES,
 L_CALPHA, L_SALPHA, L_CBETA, L_SBETA) = range(_L, _L + 23)  # the last four: cos/sin of the phases
# ---- P: task (observation scales, reward weights, bounds)
_K = _L + 23
K_XS, K_VS, K_WR, K_WT, K_WE, K_MAXD, K_OBSB, K_OBSFULL, K_OBSACT = range(_K, _K + 9)
# ---- P: actuators, column A_BASE + N_ACT * d + field
A_BASE = _K + 9
A_UM, A_QUANT, A_RHO, A_UMIN, A_UH, A_UF, A_OMEGA, A_FLIP, A_SCALE = range(9)
N_ACT = 9
# ---- P: fault schedules, block W_BASE + W_SIZE * (3 * kind + d), kind 0: u_h, 1: u_f
MAX_WINDOWS = 8
W_BASE = A_BASE + 3 * N_ACT
W_SIZE = 2 * MAX_WINDOWS + 4  # windows (t_on, t_off)..., n_windows, period, on_time, start
# ---- P: numerics appended after the schedules
P_MAXSUB = W_BASE + 6 * W_SIZE  # most substeps per control period (beyond: diverged)
N_PARAM = P_MAXSUB + 1

# ---- S: info block (offsets inside it)
I_T, I_ENERGY, I_MAXD = 0, 1, 2
I_REW = 3  # reward, riser, top, effort
I_LAST = 7  # 5 x 3: commanded, saturated, quantized, applied, force
LAST_CMD, LAST_SAT, LAST_QUANT, LAST_APPLIED, LAST_FORCE = range(5)
I_FAULT = 22  # 3 x 3: u_h active, u_f active, omega(t)
I_EVENTS = 31
I_SATN = 34
I_STATUS = 37
I_NSUB = 38
I_TOP = 39
I_QCODE = 42
I_LOADT = 45  # time of the cached loads G (NaN: recompute)
I_W2 = 46  # Gershgorin bound on omega_max^2 of the current state [1/s^2]
I_FAULTV = 47  # 2 x 3: effectiveness u_h(t) (1: healthy), bias u_f(t) [N] (0: healthy)
N_INFO = 53

# status codes
OK, DIVERGED, UNSAFE = 0, 1, 2


def state_width(n_cells: int) -> int:
    return 11 * (n_cells + 1) + N_INFO
