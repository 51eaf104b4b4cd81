"""Cross-check of riser-gym's riser against an independent finite-element code (OpenSees).

The OpenSees model (2-D, the f-h plane): corotational trusses whose material starts at the stress
T (``InitStressMaterial`` over an elastic EA, so the chord force is T + EA (lambda - 1)), a dead load
T up at the top, lumped masses m dz per node (m dz / 2 + M at the top), the bottom node fixed.
That is the ``strain="exact"`` model without bending: EI is left out of the FE model and set to 1e-3 N m^2 here
(its clamp layer sqrt(EI / T) = 2 cm is far below every grid here). No damping, no loads.

Prints, for riser-gym's ``strain="paper"`` and ``strain="exact"`` on the same grid and for
OpenSees on that grid and on a fine one (the reference):

* periods: the first transverse modes and the first axial mode (riser-gym: eigenvalues of the
  discrete model linearised at rest, from its own internal forces);
* statics: the top displacement under a top force F_f = 1e4 N and under a uniform q_f = 100 N/m;
* transient: the top displacement at a few times of the free motion from the paper's shape
  (4 m z / l in f and in h).

Needs openseespy 3.7.1 (``pip install -e ".[fe]"``); its bundled libraries are loaded from the
package folder, no LD_LIBRARY_PATH needed.

    python benchmarks/opensees_crosscheck.py [--cells 20 100] [--fine 1000] [--dt 1e-3]
"""

from __future__ import annotations

import argparse
import ctypes
import importlib.util
from pathlib import Path

import numpy as np

from riser_gym.initial import initial_state
from riser_gym.params import RiserParams
from riser_gym.verification import force_jacobian, free_simulator, static_equilibrium

F_TOP = 1.0e4  # [N]
Q_UNIFORM = 100.0  # [N/m]
TIMES = (6.0, 12.0, 18.0, 24.0)  # multiples of the control period 0.06 s


def load_opensees():
    """``openseespy.opensees`` with its bundled shared libraries preloaded."""
    spec = importlib.util.find_spec("openseespylinux")
    if spec is not None:
        lib = Path(spec.origin).parent / "lib"
        for name in (
            "libquadmath.so.0",
            "libgfortran.so.4",
            "libgomp.so.1",
            "libblas.so.3",
            "liblapack.so.3",
        ):
            if (lib / name).exists():
                ctypes.CDLL(str(lib / name), mode=ctypes.RTLD_GLOBAL)
    import openseespy.opensees as ops

    return ops


# ---- riser-gym -------------------------------------------------------------------------------


def riser(strain: str) -> RiserParams:
    return RiserParams(c=0.0, EI=1e-3, strain=strain)  # bending negligible, as in the FE model


def rg_periods(r: RiserParams, n: int, modes: int = 5) -> tuple[np.ndarray, float]:
    """(first ``modes`` transverse periods, first axial period) [s] of riser-gym's discrete model
    linearised at rest: stiffness from a central difference of its internal forces."""
    dz = r.l / n
    mass = np.full(n, r.m * dz)
    mass[-1] = 0.5 * r.m * dz + r.M
    stiffness = -force_jacobian(np.zeros((3, n + 1)), free_simulator(n, r).P[0])
    out = []
    for d in (0, 2):  # f and h decouple at rest
        K = stiffness[d * n : (d + 1) * n, d * n : (d + 1) * n]
        s = 1.0 / np.sqrt(mass)
        w2 = np.linalg.eigvalsh(0.5 * (K + K.T) * s[:, None] * s[None, :])
        out.append(2 * np.pi / np.sqrt(np.sort(w2)))
    return out[0][:modes], out[1][0]


def rg_static(r: RiserParams, n: int) -> dict:
    xF = static_equilibrium(r, n, top_force=(F_TOP, 0.0, 0.0))
    xq = static_equilibrium(r, n, q=(Q_UNIFORM, 0.0, 0.0))
    return {"F f_l": xF[0, -1], "F h_l": xF[2, -1], "q f_l": xq[0, -1], "q h_l": xq[2, -1]}


def rg_transient(r: RiserParams, n: int, cfl: float = 0.9) -> np.ndarray:
    """Top (f, h) [m] at :data:`TIMES` of the free motion from the paper's shape (4 m in f and h)."""
    sim = free_simulator(n, r, cfl=cfl)
    sim.set_state(0, *initial_state("paper", (4.0, 0.0, 4.0), n, r.l))
    out, period = [], sim.numerics.control_period
    for t in TIMES:
        sim.run(np.zeros((1, 3)), int(round((t - float(sim.t[0])) / period)))
        assert abs(float(sim.t[0]) - t) < 1e-9, (sim.t[0], t)  # the same instants as OpenSees
        out.append(sim.x[0, [0, 2], -1])
    return np.asarray(out)


# ---- OpenSees ---------------------------------------------------------------------------------


def os_build(ops, r: RiserParams, n: int) -> None:
    """The pre-stressed string of n trusses in equilibrium (dead load T on the top node)."""
    dz = r.l / n
    ops.wipe()
    ops.model("basic", "-ndm", 2, "-ndf", 2)
    for j in range(n + 1):
        ops.node(j, 0.0, j * dz)
        mj = r.m * dz if j < n else 0.5 * r.m * dz + r.M
        if j > 0:
            ops.mass(j, mj, mj)
    ops.fix(0, 1, 1)
    ops.uniaxialMaterial("Elastic", 1, r.EA)
    ops.uniaxialMaterial("InitStressMaterial", 2, 1, r.T)  # stress T at zero strain (area 1)
    for k in range(n):
        ops.element("corotTruss", k + 1, k, k + 1, 1.0, 2)
    ops.timeSeries("Constant", 1)
    ops.pattern("Plain", 1, 1)
    ops.load(n, 0.0, r.T)  # the tensioner: a dead load T up
    ops.system("BandGeneral")
    ops.numberer("RCM")
    ops.constraints("Plain")
    ops.test("NormDispIncr", 1e-10, 50)  # [m]; the axial displacements here are ~1e-6 to 1e-4 m
    ops.algorithm("Newton")
    ops.integrator("LoadControl", 1.0)
    ops.analysis("Static")
    ops.analyze(1)
    ops.loadConst("-time", 0.0)


def os_periods(ops, r: RiserParams, n: int, modes: int = 5) -> tuple[np.ndarray, float]:
    os_build(ops, r, n)
    count = 3 * modes + 4
    lam = np.asarray(ops.eigen("-fullGenLapack", count))  # the default solver misses the axial mode
    trans, axial = [], []
    for i, w2 in enumerate(lam, start=1):
        v = np.array([ops.nodeEigenvector(j, i) for j in range(1, n + 1)])
        (trans if np.abs(v[:, 0]).sum() > np.abs(v[:, 1]).sum() else axial).append(2 * np.pi / np.sqrt(w2))
    return np.sort(trans)[::-1][:modes], max(axial)


def os_static(ops, r: RiserParams, n: int) -> dict:
    out = {}
    dz = r.l / n
    for case in ("F", "q"):
        os_build(ops, r, n)
        ops.timeSeries("Linear", 2)
        ops.pattern("Plain", 2, 2)
        if case == "F":
            ops.load(n, F_TOP, 0.0)
        else:
            for j in range(1, n + 1):
                ops.load(j, Q_UNIFORM * (dz if j < n else 0.5 * dz), 0.0)
        ops.integrator("LoadControl", 0.1)
        ops.analysis("Static")
        if ops.analyze(10) != 0:
            raise RuntimeError(f"OpenSees static analysis ({case}) failed")
        out[f"{case} f_l"], out[f"{case} h_l"] = ops.nodeDisp(n, 1), ops.nodeDisp(n, 2)
    return out


def os_transient(ops, r: RiserParams, n: int, dt: float = 1e-3) -> np.ndarray:
    os_build(ops, r, n)
    x0, _ = initial_state("paper", (4.0, 0.0, 4.0), n, r.l)
    for j in range(1, n + 1):
        ops.setNodeDisp(j, 1, x0[0, j], "-commit")
        ops.setNodeDisp(j, 2, x0[2, j], "-commit")
    ops.wipeAnalysis()
    ops.system("BandGeneral")
    ops.numberer("RCM")
    ops.constraints("Plain")
    ops.test("NormDispIncr", 1e-10, 50)
    ops.algorithm("Newton")
    ops.integrator("Newmark", 0.5, 0.25)
    ops.analysis("Transient")
    out, t = [], 0.0
    for target in TIMES:
        steps = int(round((target - t) / dt))
        if ops.analyze(steps, dt) != 0:
            raise RuntimeError("OpenSees transient analysis failed")
        t += steps * dt
        out.append((ops.nodeDisp(n, 1), ops.nodeDisp(n, 2)))
    return np.asarray(out)


# ---- report -----------------------------------------------------------------------------------


def main():
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter, allow_abbrev=False
    )
    ap.add_argument("--cells", type=int, nargs="+", default=[20, 100], help="riser-gym grids")
    ap.add_argument("--fine", type=int, default=1000, help="elements of the OpenSees reference")
    ap.add_argument("--dt", type=float, default=1e-3, help="OpenSees transient time step [s]")
    args = ap.parse_args()
    ops = load_opensees()
    paper, exact = riser("paper"), riser("exact")

    ref_t, ref_a = os_periods(ops, exact, args.fine)
    print("## Periods [s] (transverse modes 1-5; axial mode 1)\n")
    print("| model | grid | T1 | T2 | T3 | T4 | T5 | axial | max rel. diff. to reference |")
    print("|---|---|---|---|---|---|---|---|---|")
    print(
        f"| OpenSees | {args.fine} | " + " | ".join(f"{v:.6g}" for v in (*ref_t, ref_a)) + " | (reference) |"
    )
    for n in args.cells:
        rows = [("OpenSees", os_periods(ops, exact, n))]
        rows += [(f"riser-gym {s}", rg_periods(riser(s), n)) for s in ("paper", "exact")]
        for name, (t, a) in rows:
            rel = max(np.abs(t / ref_t - 1).max(), abs(a / ref_a - 1))
            print(f"| {name} | {n} | " + " | ".join(f"{v:.6g}" for v in (*t, a)) + f" | {rel:.1e} |")
        os_t, os_a = rows[0][1]
        rg_t, rg_a = rows[2][1]
        same = max(np.abs(rg_t / os_t - 1).max(), abs(rg_a / os_a - 1))
        print(f"| riser-gym exact vs OpenSees, same grid | {n} | | | | | | | {same:.1e} |")

    print(f"\n## Statics: top displacement [m] under F_f = {F_TOP:g} N, and under q_f = {Q_UNIFORM:g} N/m\n")
    ref = os_static(ops, exact, args.fine)
    print("| model | grid | F: f_l | F: h_l | q: f_l | q: h_l |")
    print("|---|---|---|---|---|---|")
    print(f"| OpenSees | {args.fine} | " + " | ".join(f"{ref[k]:.5g}" for k in ref) + " |")
    for n in args.cells:
        for name, vals in (
            ("OpenSees", os_static(ops, exact, n)),
            ("riser-gym paper", rg_static(paper, n)),
            ("riser-gym exact", rg_static(exact, n)),
        ):
            print(f"| {name} | {n} | " + " | ".join(f"{vals[k]:.5g}" for k in ref) + " |")

    print("\n## Transient: top displacement (f, h) [m] of the free motion from the paper's shape\n")
    print("| model | grid | " + " | ".join(f"t = {t:g} s" for t in TIMES) + " |")
    print("|---|---|" + "---|" * len(TIMES))
    for n in args.cells:
        for name, traj in (
            (f"OpenSees (Newmark, dt = {args.dt:g} s)", os_transient(ops, exact, n, args.dt)),
            ("riser-gym paper", rg_transient(paper, n)),
            ("riser-gym exact", rg_transient(exact, n)),
            ("riser-gym exact, cfl_safety 0.05", rg_transient(exact, n, cfl=0.05)),
        ):
            print(f"| {name} | {n} | " + " | ".join(f"{f:+.4f}, {h:+.4f}" for f, h in traj) + " |")


if __name__ == "__main__":
    main()
