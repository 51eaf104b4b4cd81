"""Training the sign estimator of :mod:`agents.policy.sign_lift` (``riser-gym train-sign``).

The estimator is fit by supervised learning with DAgger (Ross et al. 2011): rollouts of the lifted
policy driven by the current estimate (plus random wrong-sign segments), labelled with the true
omega, aggregated over iterations; the paper scenario only, on seeds from 10_000 on (disjoint from
the benchmark's).

    riser-gym train-sign --out runs/sign_adaptive      # --force to redo
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from agents.policy.sign_lift import N_OBS, SignAdaptiveAgent, make_estimator, transitions


def collect(
    agent: SignAdaptiveAgent,
    n_envs: int,
    seed: int,
    steps: int,
    explore: float,
    rng: np.random.Generator,
    use_estimate: bool,
):
    """Roll out ``n_envs`` paper-scenario envs for ``steps`` steps.

    The signs used are the estimate with random wrong-sign segments of 1-5 s (``explore``: the
    fraction of time, roughly), or, without an estimator yet, random signs redrawn about every
    10 s. Returns transitions (n, steps, 27), episode ids (n, steps), labels omega (n, steps, 3)
    and the accuracy of the estimate along the rollout.
    """
    from riser_gym.vector import RiserVesselVectorEnv

    venv = RiserVesselVectorEnv(
        num_envs=n_envs, scenario="paper", include_action=True, autoreset_mode="SAME_STEP"
    )
    obs, info = venv.reset(seed=seed)
    agent.reset()
    trans = np.zeros((n_envs, steps, 2 * N_OBS + 3), np.float32)
    labels = np.zeros((n_envs, steps, 3), np.float32)
    episode = np.zeros((n_envs, steps), np.int64)
    ep = np.zeros(n_envs, np.int64)
    random_sign = rng.choice([-1.0, 1.0], size=(n_envs, 3))
    wrong_until = np.zeros((n_envs, 3))
    hits = total = 0
    start = np.ones(n_envs, bool)
    for t in range(steps):
        truth = info["omega"].astype(np.float32)
        if use_estimate:
            begin = (rng.random((n_envs, 3)) < explore / 50.0) & (wrong_until <= t)
            wrong_until = np.where(begin, t + rng.integers(16, 83, (n_envs, 3)), wrong_until)
            agent.sign_override = lambda est, w=wrong_until > t, tr=truth: np.where(w, -tr, est)
        else:
            random_sign = np.where(rng.random((n_envs, 3)) < 1.0 / 166.0, -random_sign, random_sign)
            agent.sign_override = lambda est, r=random_sign: r
        prev = obs
        action, _ = agent.predict(obs, episode_start=start)
        if use_estimate and t > 0:
            ok = ~start
            hits += int((agent.last_estimate[ok] == truth[ok]).sum())
            total += 3 * int(ok.sum())
        obs, _, term, trunc, info = venv.step(action)
        done = term | trunc
        after = obs.copy()
        lab = info["omega"].copy()
        for i in np.flatnonzero(done):  # the transition ends at the terminal observation
            after[i] = info["final_obs"][i]
            lab[i] = info["final_info"]["omega"][i]
        trans[:, t] = transitions(prev, after)
        labels[:, t] = lab
        episode[:, t] = ep
        ep += done
        start = done
    venv.close()
    agent.sign_override = None
    return trans, episode, labels, (hits / total if total else float("nan"))


def batch_windows(trans, episode, labels, env_idx, end_idx, window: int):
    """Training windows ending at (env_idx, end_idx): transitions (n, window, 27) (zero outside
    the episode), the valid mask and the labels (n, 3)."""
    t = end_idx[:, None] + np.arange(-window + 1, 1)[None, :]
    tc = np.clip(t, 0, None)
    valid = (t >= 0) & (episode[env_idx[:, None], tc] == episode[env_idx, end_idx][:, None])
    x = trans[env_idx[:, None], tc] * valid[..., None]
    return x, valid, labels[env_idx, end_idx]


def fit(model, data, window: int, epochs: int, rng: np.random.Generator, lr: float = 1e-3):
    import torch

    opt = torch.optim.Adam(model.parameters(), lr=lr)
    idx = np.concatenate([np.stack([np.full(len(e), k), e, s], 1) for k, (_, _, _, e, s) in enumerate(data)])
    for _ in range(epochs):
        rng.shuffle(idx)
        for i in range(0, len(idx), 512):
            chunk = idx[i : i + 512]
            xs, vs, ys = [], [], []
            for k in np.unique(chunk[:, 0]):
                sel = chunk[chunk[:, 0] == k]
                tr, ep, lab = data[k][:3]
                x, v, y = batch_windows(tr, ep, lab, sel[:, 1], sel[:, 2], window)
                xs.append(x)
                vs.append(v)
                ys.append(y)
            x = torch.from_numpy(np.concatenate(xs))
            v = torch.from_numpy(np.concatenate(vs))
            y = torch.from_numpy((np.concatenate(ys) > 0).astype(np.float32))
            loss = torch.nn.functional.binary_cross_entropy_with_logits(model(x, v), y)
            opt.zero_grad()
            loss.backward()
            opt.step()
    return float(loss.item())


def train(
    out: str | Path = "runs/sign_adaptive",
    base: str = "ppo_known",
    window: int = 32,
    hidden: int = 64,
    iterations: int = 4,
    n_envs: int = 64,
    steps: int = 3333,
    epochs: int = 3,
    seed: int = 10_000,
    explore: float = 0.2,
    mirror_fg: bool = True,
    force: bool = False,
) -> Path:
    """DAgger training of the sign estimator of ``base`` (a known-direction agent to lift, or a
    privileged teacher to feed the estimate; then ``mirror_fg`` does not apply); writes
    estimator.pt, config.json and curve.png to ``out``. A folder that holds files is refused unless ``force`` (deletes those three first)."""
    import torch

    from riser_gym.files import prepare_out_dir

    torch.manual_seed(seed)
    torch.set_num_threads(1)
    out = prepare_out_dir(out, force=force, outputs=("estimator.pt", "config.json", "curve.png", ".*.tmp"))
    rng = np.random.default_rng(seed)
    model = make_estimator(hidden)
    cfg = {
        "base": base,
        "mirror_fg": mirror_fg,
        "window": window,
        "hidden": hidden,
        "iterations": iterations,
        "n_envs": n_envs,
        "steps": steps,
        "epochs": epochs,
        "seed": seed,
        "explore": explore,
        "history": [],
    }
    _save(out, model, cfg)
    agent = SignAdaptiveAgent(out.resolve())  # a path: never a shipped name
    if agent.privileged and mirror_fg:  # a teacher gets the estimate as an input: nothing to mirror
        cfg["mirror_fg"] = False
        _save(out, model, cfg)
    data = []
    t0 = time.time()
    for it in range(iterations):
        tr, ep, lab, acc = collect(agent, n_envs, seed + 1000 * it, steps, explore, rng, use_estimate=it > 0)
        ends = np.arange(0, steps, 2)
        env_idx, end_idx = np.repeat(np.arange(n_envs), len(ends)), np.tile(ends, n_envs)
        data.append((tr, ep, lab, env_idx, end_idx))
        if it == 0:
            flat = tr.reshape(-1, tr.shape[-1])
            model.mean.copy_(torch.from_numpy(flat.mean(0)))
            model.std.copy_(torch.from_numpy(flat.std(0) + 1e-6))
        model.train()
        loss = fit(model, data, window, epochs, rng)
        model.eval()
        agent.estimator.load_state_dict(model.state_dict())
        cfg["history"].append(
            {
                "iteration": it,
                "rollout_sign_accuracy": None if np.isnan(acc) else acc,
                "loss": loss,
                "samples": int(sum(len(d[3]) for d in data)),
                "wall_s": round(time.time() - t0, 1),
            }
        )
        print(cfg["history"][-1], flush=True)
        _save(out, model, cfg)
    from agents.training.train import machine_info

    cfg["wall_time_s"] = round(time.time() - t0, 1)
    cfg["machine"] = machine_info()
    _save(out, model, cfg)
    plot_history(out)
    return out


def _save(out: Path, model, cfg: dict) -> None:
    """estimator.pt (a state dict: tensors only) and config.json, each replaced atomically."""
    import io

    import torch

    from riser_gym.files import atomic_write

    buf = io.BytesIO()
    torch.save(model.state_dict(), buf)
    atomic_write(out / "estimator.pt", buf.getvalue())
    atomic_write(out / "config.json", json.dumps(cfg, indent=1) + "\n")


def plot_history(run: str | Path) -> Path:
    """curve.png: training loss and the estimate's accuracy along the rollouts, per DAgger iteration."""
    from riser_gym.files import subplots

    run = Path(run)
    hist = json.loads((run / "config.json").read_text())["history"]
    it = [h["iteration"] for h in hist]
    fig, ax = subplots(figsize=(6, 3.5))
    ax.semilogy(it, [h["loss"] for h in hist], "-o", label="BCE loss (last batch)")
    acc = [
        (h["iteration"], 1.0 - h["rollout_sign_accuracy"])
        for h in hist
        if h["rollout_sign_accuracy"] is not None
    ]
    ax.semilogy([a[0] for a in acc], [a[1] for a in acc], "-s", label="sign error rate along the rollouts")
    ax.set_xlabel("DAgger iteration")
    ax.set_title(f"sign estimator ({run.name})")
    ax.legend(fontsize=8)
    fig.tight_layout()
    from riser_gym.files import save_figure

    save_figure(fig, run / "curve.png", dpi=100)
    return run / "curve.png"
