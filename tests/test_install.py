"""The package imports and runs when no cache location (nor its own folder) is writable."""

import json
import os
import subprocess
import sys
from pathlib import Path

import riser_gym

CODE = (
    "import json, gymnasium as gym, riser_gym, riser_gym._jit as j; e = gym.make('RiserVessel-v0');"
    "e.reset(seed=0); o = e.step(e.action_space.sample())[0];"
    "print(json.dumps({'cache': j.ensure_cache() is not None, 'dir': j.ensure_cache(), 'obs': float(o[0])}))"
)


def run(**env):
    r = subprocess.run(
        [sys.executable, "-c", CODE], env={**os.environ, **env}, capture_output=True, text=True, check=True
    )
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_unwritable_user_cache_falls_back_to_temp_dir():
    out = run(XDG_CACHE_HOME="/dev/null/nope")
    assert out["cache"] and "riser_gym_numba" in out["dir"]


def test_no_writable_cache_disables_caching_and_still_runs():
    out = run(NUMBA_CACHE_DIR="/dev/null/nope")
    assert out["cache"] is False and out["dir"] is None and abs(out["obs"]) < 100


def test_package_folder_is_never_written():
    pkg = Path(riser_gym.__file__).parent
    assert not list(pkg.rglob("*.nbi")) and not list(pkg.rglob("*.nbc"))
