"""Loading agents and training configs runs no code from files (GitHub issue #12, items 1 and 3)."""

import ast
import json
import os
import pickle
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

ROOT = Path(__file__).resolve().parents[1]
EK = {"scenario": "paper", "include_action": True, "episode_seconds": 3.0}


class _Evil:
    """Unpickling this creates the file ``path``."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        import builtins

        return builtins.open, (self.path, "w")


def _plant(folder: Path, marker: Path) -> Path:
    """A legacy-looking agent folder whose model.zip and vecnormalize.pkl would create ``marker``."""
    import base64

    folder.mkdir(parents=True)
    (folder / "config.json").write_text(json.dumps({"algo": "ppo", "frame_stack": 1, "env_kwargs": {}}))
    (folder / "vecnormalize.pkl").write_bytes(pickle.dumps(_Evil(marker)))
    blob = base64.b64encode(pickle.dumps(_Evil(marker))).decode()
    with zipfile.ZipFile(folder / "model.zip", "w") as z:
        z.writestr("data", json.dumps({"policy_class": {":type:": "<class 'x'>", ":serialized:": blob}}))
        z.writestr("_stable_baselines3_version", "2.3.0")
    return folder


def test_planted_folder_is_effective_when_trusted(tmp_path):
    """The planted files really run code when unpickled (so the tests below can fail)."""
    marker = tmp_path / "MARKER"
    _plant(tmp_path / "ppo", marker)
    from agents.policy.loading import load_agent

    with pytest.raises(Exception):  # noqa: B017  (the fake model is not loadable after it ran)
        load_agent(tmp_path / "ppo", trust_pickle=True)
    assert marker.exists()


def test_shipped_name_is_the_shipped_model_whatever_the_cwd_holds(tmp_path, monkeypatch):
    from agents.policy.loading import MODELS_DIR, is_agent, load_agent

    marker = tmp_path / "MARKER"
    for name in ("ppo", "ppo_known", "zero", "ppo_known_seed0"):
        _plant(tmp_path / name, marker)
    (tmp_path / "cwd").mkdir()
    monkeypatch.chdir(tmp_path / "cwd")  # ../ppo_known_seed0 from here is a planted folder too
    agent = load_agent("ppo")
    assert agent.run == MODELS_DIR / "ppo"
    sign = load_agent("ppo_sign")  # its base is the folder beside it, not one the cwd reaches
    assert sign.base.run.resolve() == (MODELS_DIR / "ppo_known_seed0").resolve()
    assert not is_agent("zero") and is_agent("ppo") and is_agent("./ppo")
    a, _ = agent.predict(np.zeros(15, np.float32))
    assert a.shape == (3,)
    assert not marker.exists()


def riser_gym_command() -> list[str]:
    """The installed console script (``python -m`` would put the cwd on sys.path)."""
    script = Path(sys.executable).parent / "riser-gym"
    if script.exists():
        return [str(script)]
    return [sys.executable, "-c", "import sys; from agents.cli import main; sys.exit(main())"]


def test_cli_simulate_uses_the_shipped_model_in_a_planted_cwd(tmp_path):
    marker = tmp_path / "MARKER"
    for name in ("ppo", "zero"):
        _plant(tmp_path / name, marker)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    for controller in ("ppo", "zero"):
        r = subprocess.run(
            [*riser_gym_command(), "simulate", "--controller", controller, "--seconds", "1", "--out", ""],
            cwd=tmp_path,
            env=env,
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert r.returncode == 0, r.stderr
        assert f"controller {controller}" in r.stdout
    assert not marker.exists()


def test_bare_unknown_name_asks_for_a_path(tmp_path, monkeypatch):
    from agents.policy.loading import is_agent, load_agent

    (tmp_path / "myrun").mkdir()
    monkeypatch.chdir(tmp_path)
    assert is_agent("myrun")  # not a baseline: load_agent explains
    with pytest.raises(ValueError, match=r"\./myrun"):
        load_agent("myrun")
    with pytest.raises(ValueError, match="no such run folder"):
        load_agent("./missing")
    with pytest.raises(ValueError, match=r"not a shipped model .*; to load a run folder, pass its path") as e:
        load_agent("missing")  # no folder of that name here: no ./missing suggested
    assert "./missing" not in str(e.value)


def test_a_mistaken_agent_name_gets_the_fix_in_its_message(tmp_path, monkeypatch):
    from agents.policy.loading import MODELS_DIR, load_agent

    monkeypatch.chdir(tmp_path)
    with pytest.raises(ValueError) as e:  # a seed folder by its bare name
        load_agent("sac_sign_sbx_seed1")
    assert repr(str(MODELS_DIR / "sac_sign_sbx_seed1")) in str(e.value)
    with pytest.raises(ValueError, match="did you mean 'sac_sign_sbx'"):
        load_agent("SAC_SIGN_SBX")
    with pytest.raises(ValueError, match=f"relative to {tmp_path}"):
        load_agent("./missing")
    for bad in (None, 3):
        with pytest.raises(TypeError, match=f"agent {bad!r} is a {type(bad).__name__}; allowed: a shipped"):
            load_agent(bad)


def test_legacy_folder_by_path_needs_the_opt_in_and_runs_nothing(tmp_path):
    from agents.policy.loading import load_agent
    from agents.policy.serialization import LegacyRunError

    marker = tmp_path / "MARKER"
    run = _plant(tmp_path / "legacy", marker)
    with pytest.raises(LegacyRunError, match="convert-run") as e:
        load_agent(run)
    assert "--trust-pickle" in str(e.value) and "run code" in str(e.value)
    with pytest.raises(LegacyRunError):
        load_agent(str(run))
    assert not marker.exists()


def _tiny_legacy_run(folder: Path) -> Path:
    """A legacy run folder written by SB3's own save (model.zip, vecnormalize.pkl)."""
    from stable_baselines3 import PPO

    from agents.policy.stack import make_vec_env

    folder.mkdir()
    venv = make_vec_env(2, EK, 2, {"norm_obs": True, "norm_reward": True, "gamma": 0.99}, 0)
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=64,
        batch_size=64,
        n_epochs=1,
        seed=0,
        device="cpu",
        policy_kwargs={"net_arch": [16], "log_std_init": -1.0},
    )
    model.learn(128)
    model.save(str(folder / "model.zip"))
    venv.save(str(folder / "vecnormalize.pkl"))
    (folder / "config.json").write_text(
        json.dumps({"algo": "ppo", "env_kwargs": EK, "frame_stack": 2, "seed": 0, "timesteps": 128})
    )
    venv.close()
    return folder


def test_legacy_run_loads_with_trust_pickle_and_converts_bitwise(tmp_path, capsys):
    from agents.cli import main
    from agents.policy.loading import load_agent
    from agents.policy.serialization import is_legacy

    run = _tiny_legacy_run(tmp_path / "legacy")
    legacy = load_agent(run, trust_pickle=True)
    dest = tmp_path / "safe"
    assert main(["convert-run", str(run), "--out", str(dest)]) == 2  # refused without --trust-pickle
    err = capsys.readouterr().err
    assert "trust" in err and "run code" in err and not dest.exists()
    assert main(["convert-run", str(run), "--out", str(dest), "--trust-pickle"]) == 0
    assert not is_legacy(dest) and not list(dest.glob("*.pkl")) and not list(dest.glob("*.zip"))
    safe = load_agent(dest)
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(60, 4, 15)).astype(np.float32)
    for k, o in enumerate(obs):
        start = np.full(4, k % 20 == 0)
        a, _ = legacy.predict(o, episode_start=start)
        b, _ = safe.predict(o, episode_start=start)
        assert np.array_equal(a.view(np.uint32), b.view(np.uint32))


def test_shipped_folders_hold_no_pickles():
    from agents.policy.loading import MODELS_DIR, SHIPPED

    for name in SHIPPED:
        files = {p.name for p in (MODELS_DIR / name).iterdir()}
        assert not files & {"model.zip", "vecnormalize.pkl"}, name
        cfg = json.loads((MODELS_DIR / name / "config.json").read_text())
        assert "base" in cfg or {"policy.safetensors", "normalization.json"} <= files, name


def test_config_json_policy_classes_are_allowlisted(tmp_path):
    from agents.policy.loading import MODELS_DIR, load_agent

    run = tmp_path / "run"
    run.mkdir()
    for f in ("policy.safetensors", "normalization.json", "config.json"):
        (run / f).write_bytes((MODELS_DIR / "ppo" / f).read_bytes())
    cfg = json.loads((run / "config.json").read_text())
    cfg["policy"]["kwargs"]["activation_fn"] = "os.system"
    (run / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(ValueError, match="activation_fn='os.system' is not allowed"):
        load_agent(run)


# ---- the YAML's policy_kwargs ------------------------------------------------------------------


def _old_parse(s):
    """The previous parser (eval with dict and nn): used here on trusted strings only."""
    import torch.nn as nn

    return eval(compile(ast.parse(s, mode="eval"), "<policy_kwargs>", "eval"), {"dict": dict, "nn": nn})


def _yaml(tmp_path, policy_kwargs: str) -> Path:
    path = tmp_path / "hp.yml"
    path.write_text(
        f"RiserVessel-v0:\n  n_envs: 2\n  policy: 'MlpPolicy'\n  policy_kwargs: {json.dumps(policy_kwargs)}\n"
    )
    return path


@pytest.mark.parametrize(
    "text",
    [
        "__import__('os').system('touch MARKER')",
        "dict(net_arch=[64], activation_fn=__import__('os').system('touch MARKER'))",
        "dict(net_arch=[open('MARKER', 'w')])",
        "dict(**{'net_arch': [64]})",
        "[x for x in (1, 2)]",
        "dict(activation_fn=nn.Module)",
        "dict(activation_fn=os.system)",
        "(lambda: 1)()",
        "dict(a=1) if True else 0",
        "[64, 64]",
    ],
)
def test_policy_kwargs_that_are_not_data_are_refused(text, tmp_path, monkeypatch):
    from agents.policy.config import split_hyperparams
    from agents.training.config import load_hyperparams

    monkeypatch.chdir(tmp_path)
    with pytest.raises(ValueError, match="policy_kwargs"):
        split_hyperparams(load_hyperparams("ppo", _yaml(tmp_path, text)))
    assert not (tmp_path / "MARKER").exists()


def test_policy_kwargs_refusal_names_what_is_allowed():
    from agents.policy.config import parse_policy_kwargs

    with pytest.raises(ValueError, match=r"policy_kwargs=.*allowed: literals.*nn\.ReLU"):
        parse_policy_kwargs("__import__('os')")


def test_allowed_policy_kwargs_parse_as_before(tmp_path):
    import torch.nn as nn

    from agents.policy.config import parse_policy_kwargs, split_hyperparams
    from agents.training.config import CONFIG_DIR, load_hyperparams

    for algo in ("ppo", "sac"):
        raw = load_hyperparams(algo)["policy_kwargs"]
        assert parse_policy_kwargs(raw) == _old_parse(raw)
        assert split_hyperparams(load_hyperparams(algo, CONFIG_DIR / f"{algo}.yml"))[0][
            "policy_kwargs"
        ] == _old_parse(raw)
    for text in (
        "dict(net_arch=dict(pi=[64, 64], vf=[32]), activation_fn=nn.Tanh, ortho_init=False, log_std_init=-2.5)",
        "{'net_arch': [8, 8], 'activation_fn': nn.ELU, 'squash_output': True}",
        "dict(net_arch=(64,), activation_fn=nn.LeakyReLU, optimizer_kwargs=dict(eps=1e-5))",
        "dict(activation_fn=nn.GELU)",
        "dict(activation_fn=nn.SiLU, net_arch=[])",
    ):
        assert parse_policy_kwargs(text) == _old_parse(text)
    assert parse_policy_kwargs("dict(activation_fn=th.nn.ReLU)") == {"activation_fn": nn.ReLU}
    assert parse_policy_kwargs("dict(activation_fn=torch.nn.Tanh)") == {"activation_fn": nn.Tanh}
    assert parse_policy_kwargs({"net_arch": [4]}) == {"net_arch": [4]} and parse_policy_kwargs(None) == {}
