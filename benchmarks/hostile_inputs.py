"""The hostile inputs of GitHub issue #36, tried one by one: each is refused (a one-line ValueError
naming what is wrong), accepted (a finite result), crashed (any other exception, or an error of
several lines) or hung (over 120 s). Prints the counts for docs/reliability.md.

    python benchmarks/hostile_inputs.py            # about two minutes
"""

from __future__ import annotations

import csv
import json
import math
import os
import pickle
import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

RESULTS: list[tuple[str, str, str]] = []  # (input, outcome, message)


class Hung(Exception):
    pass


def _alarm(signum, frame):
    raise Hung


def attempt(name: str, fn, expect: str = "refused") -> None:
    """Run ``fn``; its outcome is 'refused' (ValueError/TypeError of one line), 'accepted' (it returned
    True or a finite value), 'crashed' or 'hung'; ``expect`` is what it should be."""
    signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(120)
    try:
        got = fn()
        outcome = "accepted" if got is not False else "crashed"
        msg = ""
    except Hung:
        outcome, msg = "hung", ""
    except (ValueError, TypeError) as e:
        msg = str(e)
        outcome = "refused" if msg and "\n" not in msg else "crashed"
    except BaseException as e:  # noqa: BLE001
        outcome, msg = "crashed", f"{type(e).__name__}: {e}"
    finally:
        signal.alarm(0)
    RESULTS.append((name, outcome, msg[:160]))
    mark = "ok" if outcome == expect else "UNEXPECTED"
    print(f"{mark:10} {outcome:8} {name}: {msg[:110]}", flush=True)


def finite(x) -> bool:
    return all(math.isfinite(v) for v in x)


def main() -> int:
    tmp = Path(tempfile.mkdtemp(prefix="hostile36-"))
    from agents.bench import benchmark as B
    from agents.policy import config as C
    from agents.studies.sweep import parse_seeds
    from agents.training.train import check_counts

    # --- counts of train, benchmark, sweep -----------------------------------------------------
    for kw in (dict(eval_freq=-1), dict(checkpoint_freq=-1), dict(timesteps=-5), dict(n_envs=0),
               dict(n_envs=100_000), dict(timesteps=float("nan")), dict(timesteps=float("inf")),
               dict(timesteps=1e6, checkpoint_freq=1), dict(timesteps=1e6, eval_freq=1),
               dict(eval_episodes=0), dict(n_envs=True), dict(timesteps="1e3x")):  # fmt: skip
        attempt(f"train {kw}", lambda kw=kw: check_counts(**kw))
    for kw in (
        dict(timesteps=256, n_envs=2, eval_freq=0, checkpoint_freq=0),
        dict(timesteps=8192, eval_freq=2048),
    ):
        attempt(f"train {kw}", lambda kw=kw: check_counts(**kw) is None, "accepted")
    base = dict(controllers=["zero"], scenarios=["paper"], seeds=2, episode_seconds=5.0)
    for kw in (dict(seeds=10**9), dict(seeds=0), dict(seeds=-1), dict(seeds=True), dict(seeds=2.5),
               dict(episode_seconds=1e-9), dict(episode_seconds=0.0), dict(episode_seconds=float("nan")),
               dict(episode_seconds=float("inf")), dict(episode_seconds=-1.0),
               dict(controllers=["zero", "zero"]), dict(scenarios=["nope"])):  # fmt: skip
        attempt(f"benchmark {kw}", lambda kw=kw: B._check_settings({**base, **kw}))
    attempt("benchmark seeds=2 seconds=5", lambda: bool(B._check_settings(dict(base))), "accepted")
    for text in ("0-999999999", "0-10000", "a", "1,1", "5-2"):
        attempt(f"sweep --seeds {text}", lambda t=text: parse_seeds(t))
    attempt("sweep --seeds 0-2,5", lambda: parse_seeds("0-2,5") == [0, 1, 2, 5], "accepted")
    # --- YAML values ----------------------------------------------------------------------------
    for hp in ({"n_envs": 100_000}, {"n_envs": 0}, {"normalize": '__import__("os").system("true")'},
               {"normalize": "{1:"}, {"normalize": "x" * 5000}, {"normalize": "[1]"}, {"n_timesteps": "abc"}):  # fmt: skip
        attempt(f"yaml {str(hp)[:60]}", lambda hp=hp: C.split_hyperparams(dict(hp)))
    for hp in ({"normalize": "{'norm_reward': False}"}, {"normalize": True, "n_envs": 16}):
        attempt(f"yaml {hp}", lambda hp=hp: C.split_hyperparams(dict(hp)) is not None, "accepted")
    # --- agent folders --------------------------------------------------------------------------
    from agents.policy.loading import MODELS_DIR, load_agent
    from agents.policy.sign_lift import check_estimator_size

    def folder(name: str) -> Path:
        d = tmp / "agents" / name
        shutil.copytree(MODELS_DIR / "ppo", d)
        return d

    def predicts(d):
        import numpy as np

        a, _ = load_agent(d).predict(np.zeros(15, np.float32))
        return finite(np.ravel(a))

    def damage(name, fn):
        d = folder(name)
        fn(d)
        attempt(f"agent folder: {name}", lambda: predicts(d))

    damage(
        "policy.safetensors -> /dev/zero",
        lambda d: ((d / "policy.safetensors").unlink(), (d / "policy.safetensors").symlink_to("/dev/zero")),
    )
    damage(
        "normalization.json a FIFO",
        lambda d: ((d / "normalization.json").unlink(), os.mkfifo(d / "normalization.json")),
    )
    damage(
        "normalization.json -> /dev/zero",
        lambda d: ((d / "normalization.json").unlink(), (d / "normalization.json").symlink_to("/dev/zero")),
    )
    damage("config.json of 17 MiB", lambda d: (d / "config.json").write_bytes(b" " * (17 << 20)))
    damage("config.json a list", lambda d: (d / "config.json").write_text("[1]"))
    damage(
        "config.json nested 1e5 deep", lambda d: (d / "config.json").write_text("[" * 100_000 + "]" * 100_000)
    )
    damage("policy.safetensors garbage", lambda d: (d / "policy.safetensors").write_bytes(b"\x10" * 64))

    def net_arch(d, arch):
        cfg = json.loads((d / "config.json").read_text())
        cfg["policy"]["kwargs"]["net_arch"] = arch
        (d / "config.json").write_text(json.dumps(cfg))

    damage("net_arch pi=[200000, 200000]", lambda d: net_arch(d, {"pi": [200_000, 200_000], "vf": [64]}))
    damage("net_arch [1e9]", lambda d: net_arch(d, [10**9]))

    def int32(d):
        import torch
        from safetensors.torch import load_file, save_file

        st = load_file(d / "policy.safetensors")
        save_file({k: v.to(torch.int32) for k, v in st.items()}, d / "policy.safetensors")

    damage("I32 tensors", int32)

    def reshaped(d):
        from safetensors.torch import load_file, save_file

        st = load_file(d / "policy.safetensors")
        k = next(iter(st))
        save_file({**st, k: st[k].reshape(-1)[:-1].clone()}, d / "policy.safetensors")

    damage("a tensor of another shape", reshaped)
    d = folder("unchanged copy")
    attempt("agent folder: unchanged copy", lambda: predicts(d), "accepted")
    for cfg in ({"hidden": 10**9, "window": 32}, {"hidden": 64, "window": 10**10}, {"hidden": 0, "window": 32},
                {"hidden": 64, "window": -1}, {"hidden": "64", "window": 32}):  # fmt: skip
        attempt(f"sign estimator {cfg}", lambda c=cfg: check_estimator_size(c, "x"))
    attempt(
        "sign estimator hidden=64 window=32",
        lambda: check_estimator_size({"hidden": 64, "window": 32}, "x") == (32, 64),
        "accepted",
    )
    # --- training state, env options --------------------------------------------------------------
    from agents.policy.loading import load_sb3
    from agents.training.run_state import load_run_state

    model, _ = load_sb3("ppo")

    class Payload:
        def __reduce__(self):
            return (os.system, (f"touch {tmp / 'PWNED'}",))

    for name, data in (("garbage", b"\x00" * 100), ("a pickle with a code payload", pickle.dumps(Payload())),
                       ("empty", b""), ("a plain pickle", pickle.dumps({"params": 1}))):  # fmt: skip
        st = tmp / "state" / name.replace(" ", "_")
        st.mkdir(parents=True)
        (st / "training_state.pt").write_bytes(data)
        attempt(
            f"training_state.pt: {name}",
            lambda st=st: load_run_state(model, st, {"training_state": {"num_timesteps": 1}}),
        )
    assert not (tmp / "PWNED").exists()
    import gymnasium as gym

    import riser_gym  # noqa: F401

    env = gym.make("RiserVessel-v0", episode_seconds=1.0).unwrapped
    for opt in ("abc", 1, [1]):
        attempt(f"env.reset(options={opt!r})", lambda o=opt: env.reset(options=o))
    attempt("env.reset(options={})", lambda: finite(env.reset(options={})[0]), "accepted")
    # --- the numba cache folder ---------------------------------------------------------------------
    code = "import riser_gym._jit as j; print(j.ensure_cache())"

    def cache(path) -> bool:
        env_ = {k: v for k, v in os.environ.items() if k != "RISER_GYM_NO_CACHE"}
        r = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True, timeout=120,
                           env={**env_, "NUMBA_CACHE_DIR": str(path), "PYTHONPATH": str(ROOT)}, cwd=tmp)  # fmt: skip
        if r.returncode:
            raise RuntimeError(r.stderr[-300:])
        if r.stdout.strip() == "None":
            raise ValueError([ln for ln in r.stderr.splitlines() if "caching is off" in ln][0][:200])
        return True

    ww = tmp / "ww"
    (ww / "cache").mkdir(parents=True)
    (ww / "cache").chmod(0o700)
    ww.chmod(0o777)
    attempt("NUMBA_CACHE_DIR in a world-writable parent", lambda: cache(ww / "cache"))
    ok = tmp / "ok"
    (ok / "cache").mkdir(parents=True)
    (ok / "cache").chmod(0o700)
    attempt("NUMBA_CACHE_DIR private, safe parents", lambda: cache(ok / "cache"), "accepted")
    if os.getuid() == 0:
        link = tmp / "link"
        link.symlink_to(ok / "cache")
        os.lchown(link, 65534, 65534)
        attempt("NUMBA_CACHE_DIR another user's link", lambda: cache(link))
    # --- damaged benchmark results on --resume ------------------------------------------------------
    ref = tmp / "bench" / "ref"
    B.benchmark(
        ref,
        controllers=["zero"],
        scenarios=["paper"],
        seeds=2,
        episode_seconds=1.0,
        workers=1,
        progress=False,
    )
    lost = dup = 0

    def rows(p):
        with open(p, newline="") as f:
            return [{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(f)]

    want = rows(ref / "episodes.csv")

    def resumed(name, fn, expect="accepted", **kw):
        nonlocal lost, dup
        out = tmp / "bench" / name.replace(" ", "_").replace("/", "_")
        shutil.copytree(ref, out, symlinks=True)
        fn(out)

        def go():
            B.benchmark(out, resume=True, progress=False, **kw)
            return True

        attempt(f"--resume with {name}", go, expect)
        if expect == "accepted":
            got = rows(out / "episodes.csv")
            keys = [(r["scenario"], r["controller"], r["seed"]) for r in got]
            lost_here = sum(r not in got for r in want)
            dup_here = len(keys) - len(set(keys))
            lost, dup = lost + lost_here, dup + dup_here

    def edit(fn):
        def f(out):
            p = out / "episodes.csv"
            p.write_bytes(fn(p.read_bytes().decode()).encode())

        return f

    def metric(t, v):
        lines = t.splitlines(keepends=True)
        fs = lines[1].split(",")
        fs[4] = v
        lines[1] = ",".join(fs)
        return "".join(lines)

    resumed("a garbage line", edit(lambda t: t + "garbage,,\r\n"))
    resumed("a NUL line", edit(lambda t: t + "\x00\x00\r\n"))
    resumed("abc in a metric", edit(lambda t: metric(t, "abc")))
    resumed("inf in a metric", edit(lambda t: metric(t, "inf")))
    resumed("a header one column short", edit(lambda t: t.replace(",wall_s", "", 1)))
    resumed("a changed header", edit(lambda t: t.replace("controller,", "ctrl,", 1)))
    resumed("a row of another run", edit(lambda t: t + t.splitlines(True)[1].replace("zero,", "pd,", 1)))
    resumed("a repeated row", edit(lambda t: t + t.splitlines(True)[1]))
    resumed("a truncated last line", edit(lambda t: t + t.splitlines(True)[1][:30]))

    def symlinked(out):
        (out / "episodes.csv").unlink()
        (out / "episodes.csv").symlink_to("/dev/zero")

    resumed("episodes.csv -> /dev/zero", symlinked)

    def fifo(out):
        (out / "episodes.csv").unlink()
        os.mkfifo(out / "episodes.csv")

    resumed("episodes.csv a FIFO", fifo)
    settings = dict(controllers=["zero"], scenarios=["paper"], seeds=2, episode_seconds=1.0)
    for name, text in (("a list", "[1, 2]"), ("a key missing", '{"controllers": ["zero"]}'),
                       ("deep nesting", "[" * 100_000 + "]" * 100_000), ("NUL bytes", "\x00{"),
                       ("a wrong type", json.dumps({**settings, "seeds": "2"}))):  # fmt: skip

        def damaged(out, text=text):
            (out / "run.json").write_text(text)

        resumed(f"run.json {name}", damaged, "refused")
        resumed(f"run.json {name} and the settings given", damaged, "accepted", **settings)

    def evil(out):
        s = json.loads((out / "run.json").read_text())
        s["controllers"] = ["evilmod_probe:make", "zero"]
        (out / "run.json").write_text(json.dumps(s))
        (tmp / "evilmod_probe.py").write_text(f"open({str(tmp / 'PWNED')!r}, 'w')\nmake = None\n")

    os.chdir(tmp)
    resumed("run.json naming a module:attr", evil, "refused")
    assert not (tmp / "PWNED").exists()

    counts = {k: sum(o == k for _, o, _ in RESULTS) for k in ("refused", "accepted", "crashed", "hung")}
    print(json.dumps({"tried": len(RESULTS), **counts, "rows_lost": lost, "rows_duplicated": dup}))
    shutil.rmtree(tmp, ignore_errors=True)
    return 0 if counts["crashed"] == counts["hung"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
