"""SAC trained with SBX (``library: sbx``): the saved torch policy acts as SBX's, runs resume, and
the agent loads without JAX."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

from agents.policy import sbx_weights  # noqa: E402
from agents.training import sbx as sbx_sac  # noqa: E402
from agents.training.config import CONFIG_DIR  # noqa: E402
from agents.training.train import train  # noqa: E402
from riser_gym.registration import ENV_ID  # noqa: E402

SHORT = {"scenario": "paper", "include_action": True, "episode_seconds": 2.0}  # 33 steps


def _yaml(name):
    return yaml.safe_load((CONFIG_DIR / name).read_text())[ENV_ID]


def _small_config(tmp_path, **changes):
    hp = {**_yaml("sac_sbx.yml"), "learning_starts": 64, "batch_size": 32, "buffer_size": 2000}
    hp.update(changes)
    path = tmp_path / "sbx.yml"
    path.write_text(yaml.safe_dump({ENV_ID: hp}))
    return str(path)


def test_the_sbx_config_is_sac_yml_without_gsde():
    sac, sbx = _yaml("sac.yml"), _yaml("sac_sbx.yml")
    assert sbx.pop("library") == "sbx"
    assert (sac.pop("use_sde"), sac.pop("sde_sample_freq")) == (True, 64)
    assert sac.pop("policy_kwargs") == "dict(net_arch=[256, 256], log_std_init=-3)"
    assert sbx.pop("policy_kwargs") == "dict(net_arch=[256, 256])"
    assert sac == sbx
    nogsde = _yaml("sac_nogsde.yml")  # the same on SB3's torch SAC
    assert nogsde.pop("policy_kwargs") == "dict(net_arch=[256, 256])" and nogsde == sbx


def test_sbx_settings_it_does_not_have_are_refused_before_anything_is_written(tmp_path):
    pytest.importorskip("sbx")
    out = tmp_path / "run"
    cases = [
        ({"library": "jax"}, r"library='jax'; allowed: 'sb3', 'sbx'"),
        ({"use_sde": True}, r"\{'use_sde': True\}: SBX's SAC has no gSDE"),
        ({"sde_sample_freq": 64}, r"\{'sde_sample_freq': 64\}: SBX's SAC has no gSDE"),
        ({"policy": "SimbaPolicy"}, r"policy='SimbaPolicy' is not supported; allowed: 'MlpPolicy'"),
        ({"policy_kwargs": "dict(net_arch=[8], log_std_init=-3)"}, r"policy_kwargs keys \['log_std_init'\]"),
        ({"policy_kwargs": "dict(n_critics=0)"}, r"n_critics=0; allowed: an integer >= 1"),
        ({"optimize_memory_usage": True}, r"\['optimize_memory_usage'\]: not hyperparameters of SBX's SAC; allowed: .*'qf_learning_rate'"),
        ({"param_resets": [1000]}, r"param_resets=\[1000\]: its reset counter is not in the resume state"),
        ({"init_log_std": -1.0}, r"\['init_log_std'\]: not hyperparameters"),
    ]  # fmt: skip
    for change, msg in cases:
        with pytest.raises(ValueError, match=msg):
            train("sac", out=out, config=_small_config(tmp_path, **change), env_kwargs=SHORT, progress=False)
        assert not out.exists()
    ppo = {**_yaml("ppo.yml"), "library": "sbx"}
    (tmp_path / "ppo.yml").write_text(yaml.safe_dump({ENV_ID: ppo}))
    with pytest.raises(ValueError, match=r"library='sbx' with algo='ppo'; allowed: algo 'sac'"):
        train("ppo", out=out, config=str(tmp_path / "ppo.yml"), env_kwargs=SHORT, progress=False)
    with pytest.raises(ValueError, match=r"library='sbx' with \['clip_range', .*not hyperparameters of SBX"):
        train(out=out, config=str(tmp_path / "ppo.yml"), env_kwargs=SHORT, progress=False)  # SAC implied
    with pytest.raises(ValueError, match=r"init_from='x' with library='sbx' in the config; allowed: leave"):
        train("sac", out=out, config=_small_config(tmp_path), env_kwargs=SHORT, init_from="x", progress=False)
    assert not out.exists()
    # gSDE given off, SBX-only keys and an integer ent_coef are taken; library: sbx implies SAC
    off = {"use_sde": False, "sde_sample_freq": -1, "qf_learning_rate": 1e-3, "ent_coef": 1}
    train(out=out, config=_small_config(tmp_path, **off), timesteps=80, env_kwargs=SHORT, n_envs=2,
          eval_freq=0, checkpoint_freq=0, progress=False)  # fmt: skip
    cfg = json.loads((out / "config.json").read_text())
    assert (cfg["algo"], cfg["timesteps"]) == ("sac", 80)


def test_without_sbx_the_cli_says_which_extra_in_one_line(tmp_path):
    code = (
        "import sys; sys.modules['sbx'] = None\n"
        "from agents.cli import main\n"
        f"sys.exit(main(['train', '--config', {_small_config(tmp_path)!r}, '--out', {str(tmp_path / 'r')!r}]))\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert res.returncode == 2 and not (tmp_path / "r").exists()
    assert res.stderr == "riser-gym: error: library='sbx' needs SBX and JAX: pip install -e \".[sbx]\"\n"


@pytest.mark.parametrize("net_arch, n_critics", [([32, 16], 2), ({"pi": [16, 8, 8], "qf": [24]}, 3)])
def test_the_torch_policy_acts_and_values_as_sbx(tmp_path, net_arch, n_critics):
    pytest.importorskip("sbx")
    import torch

    from agents.policy.config import split_hyperparams
    from agents.policy.stack import make_vec_env
    from agents.training.config import load_hyperparams

    hp, n_envs, _, norm, stack = split_hyperparams(load_hyperparams("sac", _small_config(tmp_path)))
    hp["policy_kwargs"] = {"net_arch": net_arch, "n_critics": n_critics}
    venv = make_vec_env(n_envs, SHORT, stack, norm, seed=0)
    model = sbx_sac.make_model(venv, 0, 0, None, **hp)
    model.learn(200)  # past learning_starts: the weights are trained, not the initial ones
    tp = sbx_weights.torch_policy(model)
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(50, *venv.observation_space.shape)).astype(np.float32)
    act = rng.uniform(-1, 1, size=(50, 3)).astype(np.float32)
    with torch.no_grad():
        a_torch = tp._predict(torch.as_tensor(obs), deterministic=True).numpy()
        mean, log_std, _ = tp.actor.get_action_dist_params(torch.as_tensor(obs))
        q_torch = torch.stack(tp.critic(torch.as_tensor(obs), torch.as_tensor(act))).numpy()
        q_target = torch.stack(tp.critic_target(torch.as_tensor(obs), torch.as_tensor(act))).numpy()
    actor, qf = model.policy.actor_state, model.policy.qf_state
    dist = actor.apply_fn(actor.params, obs).distribution
    np.testing.assert_allclose(a_torch, model.policy._predict(obs, deterministic=True), atol=1e-5)
    np.testing.assert_allclose(mean.numpy(), np.asarray(dist.mean()), atol=1e-5)
    np.testing.assert_allclose(log_std.numpy(), np.log(np.asarray(dist.stddev())), atol=1e-5)
    assert q_torch.shape == (n_critics, 50, 1)
    np.testing.assert_allclose(q_torch, np.asarray(qf.apply_fn(qf.params, obs, act)), rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(
        q_target, np.asarray(qf.apply_fn(qf.target_params, obs, act)), rtol=1e-4, atol=1e-4
    )
    assert not np.allclose(q_torch, q_target)  # the target critics are copied, not the online ones twice
    venv.close()


def test_an_sbx_run_saves_resumes_and_loads_without_jax(tmp_path, capsys):
    pytest.importorskip("sbx")
    run = tmp_path / "run"
    config = _small_config(tmp_path)
    train("sac", out=run, config=config, timesteps=160, env_kwargs=SHORT, n_envs=2, eval_freq=80,
          eval_episodes=1, checkpoint_freq=80, progress=False)  # fmt: skip
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["hyperparams"]["library"] == "sbx" and cfg["policy"]["algo"] == "sac"
    assert (run / sbx_sac.STATE_FILE).exists() and (run / "checkpoints/step_80" / sbx_sac.STATE_FILE).exists()
    # the resume state restores SBX's train states: a model built afresh and loaded acts as saved
    from agents.policy import serialization as ser
    from agents.policy.config import split_hyperparams
    from agents.policy.stack import make_vec_env
    from agents.training import run_state
    from agents.training.config import load_hyperparams

    hp, _, _, norm, stack = split_hyperparams(load_hyperparams("sac", config))
    venv = make_vec_env(2, SHORT, stack, norm, seed=5)
    fresh = sbx_sac.make_model(venv, 5, 0, None, **hp)
    run_state.load_run_state(fresh, run, cfg)
    assert fresh.num_timesteps == 160 and fresh.replay_buffer.pos == 80
    import jax
    from flax import serialization

    stored = jax.tree_util.tree_leaves(serialization.msgpack_restore((run / sbx_sac.STATE_FILE).read_bytes()))
    loaded = jax.tree_util.tree_leaves(serialization.to_state_dict(sbx_sac._states(fresh)))
    assert len(loaded) == len(stored) > 50  # every train state (optimizers included) and key
    assert all(np.array_equal(a, b) for a, b in zip(loaded, stored, strict=True))
    policy, _ = ser.load_policy(run)
    saved = {k: v.numpy() for k, v in policy.state_dict().items()}
    rebuilt = {k: v.numpy() for k, v in sbx_weights.torch_policy(fresh).state_dict().items()}
    assert saved.keys() == rebuilt.keys() and all(np.array_equal(saved[k], rebuilt[k]) for k in saved)
    with pytest.raises(ValueError, match=r"sbx_state.msgpack: .* has shape"):  # another network's state
        small = sbx_sac.make_model(venv, 5, 0, None, **{**hp, "policy_kwargs": {"net_arch": [8]}})
        sbx_sac.load_state(small, (run / sbx_sac.STATE_FILE).read_bytes())
    venv.close()
    train(out=run, resume=True, timesteps=240, progress=False)
    cfg2 = json.loads((run / "config.json").read_text())
    assert (
        cfg2["timesteps"] == 240 and cfg2["training_state"]["n_updates"] > cfg["training_state"]["n_updates"]
    )
    assert list(np.load(run / "evaluations.npz")["timesteps"]) == [80, 160, 240]
    # a top level without SBX's state is not resumed from: the latest checkpoint is, and it says so
    (run / sbx_sac.STATE_FILE).unlink()
    capsys.readouterr()
    train(out=run, resume=True, timesteps=320, progress=False)
    err = capsys.readouterr().err
    assert f"resuming from {run / 'checkpoints' / 'step_240'} (240 steps)" in err
    assert "holds no replay_buffer.npz: the replay buffer starts empty" in err
    # a torch-only user: agents.load and an episode with sbx, jax and flax unimportable
    code = (
        "import sys; sys.modules.update(sbx=None, jax=None, flax=None)\n"
        "import numpy as np, agents\n"
        f"a = agents.load({str(run)!r}); env = a.make_env(); obs, _ = env.reset(seed=0); done = False\n"
        "while not done:\n"
        "    obs, r, term, trunc, _ = env.step(a.predict(obs)[0]); done = term or trunc\n"
        "print('ok', np.isfinite(obs).all(), a.name)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0 and res.stdout.split() == ["ok", "True", "sac_sbx"], res.stderr[-2000:]
