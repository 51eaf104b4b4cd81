"""A learned controller for the unknown control direction: sign-equivariant lift + learned sign estimator.

The plant is symmetric in the control direction: the force reaching the vessel under gain
omega_d and command a_d equals the force under +1 and command omega_d a_d (saturation and the
hysteresis quantizer are odd, u_h scales), except for the bias fault u_f, whose sign the gain
flips too (100 N in the paper scenario, 5e-5 u_M; with u_f = 0 the two trajectories are
bitwise equal, ``tests/test_sign_adaptive.py``). So a policy trained with the direction known
(``ppo_known``, omega = +1) controls any direction s once its commands are multiplied by s and
the actions in its observation (``include_action``) are multiplied by s too. The riser is also
symmetric in f and g (same loads and stiffness in both transverse directions), and the shipped
known-direction policy controls f better than g (0.17 m vs 0.50 m RMS), so with ``mirror_fg``
the g command is the policy's f command for the f/g-swapped observation (a second frame stack).

What is left is to know s. The estimator (:func:`make_estimator`) learns it from the recent
history of the observations (12 boundary values and the last action): for each transition of
the last ``window`` steps a shared MLP embeds (obs_{t-1}, obs_t - obs_{t-1}, a_{t-1}), the
embeddings are averaged over the window and an MLP gives one logit per direction for
omega_d = +1. It is trained by supervised learning with DAgger (Ross et al. 2011): rollouts of
the lifted policy driven by the current estimate (plus random wrong-sign segments), labelled
with the true omega, aggregated over iterations. Only the paper scenario is used for training
(seeds from 10_000 on, disjoint from the benchmark's); flips of omega in time (``sign_flip``)
are not in the training data. This is the adaptation-module idea of RMA (Kumar et al. 2021)
applied to the sign of the control gain.

With a privileged teacher as the base (a run of ``privileged: true``,
:class:`agents.vec_adapter.PrivilegedObs`) there is no lift: the estimate takes omega's place in
the teacher's input (omega, the fault features, omega_d * obs), so the teacher's own learned use
of omega acts on the estimate. That is RMA's second phase, the adaptation module regressing the
privileged variable the teacher was trained with. The fault features are fed as their values at
reset of the teacher's training env; this is allowed only for teachers trained on ``paper``,
where they are the same at every step of every episode, so omega is the one privileged variable
the teacher ever saw vary.

    riser-gym train-sign --out runs/sign_adaptive      # about 2 min on 2 cores (--force to redo)
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np

from agents.trained import TrainedAgent, agent_name, is_path, model_dir
from riser_gym import observation
from riser_gym.policy import BatchedPolicy

N_OBS = observation.N_BOUNDARY  # boundary observation; the env's obs[12:15] is the last clipped action
# the observation with f and g exchanged (boundary values, then the action)
_SWAP_FG = observation.swap_fg(include_action=True)


def _torch():
    import torch

    return torch


def make_estimator(hidden: int = 64):
    """Transition embedding (27 -> hidden -> hidden, ReLU), mean over the window, MLP -> 3 logits."""
    torch = _torch()
    nn = torch.nn

    class SignEstimator(nn.Module):
        def __init__(self):
            super().__init__()
            self.embed = nn.Sequential(
                nn.Linear(2 * N_OBS + 3, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU()
            )
            self.head = nn.Sequential(nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, 3))
            self.register_buffer("mean", torch.zeros(2 * N_OBS + 3))
            self.register_buffer("std", torch.ones(2 * N_OBS + 3))

        def forward(self, trans, valid):
            """trans (n, window, 27) transitions, valid (n, window) mask -> logits (n, 3)."""
            h = self.embed((trans - self.mean) / self.std)
            w = valid.unsqueeze(-1).to(h.dtype)
            pooled = (h * w).sum(1) / w.sum(1).clamp(min=1.0)
            return self.head(pooled)

    return SignEstimator()


def transitions(prev_obs: np.ndarray, obs: np.ndarray) -> np.ndarray:
    """(n, 27): boundary obs before a step, its change over the step (standardised separately:
    the change is what the action moves) and the action of the step (obs[12:15])."""
    return np.concatenate(
        [prev_obs[:, :N_OBS], obs[:, :N_OBS] - prev_obs[:, :N_OBS], obs[:, N_OBS : N_OBS + 3]], axis=1
    )


def resolve_ref(folder: str | Path, ref: str) -> str:
    """A sign agent's ``base``/``estimator`` entry: a shipped name, or a path; a relative path names
    a folder beside ``folder`` (``../ppo_known_seed1``) if there is one, else is taken from the
    working directory (a run trained with ``--base runs/...``)."""
    if is_path(ref) and not Path(ref).expanduser().is_absolute() and (Path(folder) / ref).is_dir():
        return os.path.normpath(Path(folder) / ref)
    return ref


class SignAdaptiveAgent(BatchedPolicy):
    """The lifted known-direction policy driven by the learned sign estimate (``predict``/``reset``).

    ``sign_override``, when set, maps the estimate (n, 3) to the signs used instead (exploration
    while collecting data). ``last_estimate`` and ``last_sign`` hold those of the last ``predict``.
    """

    def __init__(self, run: str | Path = "ppo_sign", trust_pickle: bool = False):
        torch = _torch()
        self.run = model_dir(run)
        self.config = json.loads((self.run / "config.json").read_text())
        self.window = int(self.config["window"])
        self.base = TrainedAgent(resolve_ref(self.run, self.config["base"]), trust_pickle=trust_pickle)
        self.estimator = make_estimator(int(self.config["hidden"]))
        source = (
            model_dir(resolve_ref(self.run, self.config["estimator"]))
            if "estimator" in self.config
            else self.run
        )
        self.estimator.load_state_dict(
            torch.load(source / "estimator.pt", map_location="cpu", weights_only=True)
        )
        self.estimator.eval()
        self.env_kwargs = dict(self.base.env_kwargs)
        self.env_kwargs.pop("omega", None)
        self.name = agent_name(self.base.config, "_sign")  # sac_sign, sac_sign_sbx
        self.sign_override = None
        self.privileged = bool(self.base.config.get("privileged", False))
        self.mirror = bool(self.config.get("mirror_fg", False)) and not self.privileged
        if self.privileged:
            from agents.vec_adapter import privileged_observation

            self._features, self._bound = teacher_features(self.base.config)
            self._observe = privileged_observation
        self.reset()

    obs_dtype = np.float32

    def reset(self, n_envs: int | None = None):
        self.base.reset()
        self.last_estimate = self.last_sign = None
        super().reset(n_envs)

    def _check(self, batch):
        if batch.shape[1] != N_OBS + 3:
            raise ValueError(
                f"observation has {batch.shape[1]} values; this agent needs the boundary "
                "observation with include_action=True (15 values)"
            )

    def _begin(self, n: int):
        self._trans = np.zeros((n, self.window, 2 * N_OBS + 3), np.float32)
        self._count = np.zeros(n, np.int64)
        self._prev = None

    def estimate(self) -> np.ndarray:
        """Sign estimate (n, 3) in {-1, +1} from the current history (+1 with no history)."""
        torch = _torch()
        k = np.minimum(self._count, self.window)
        valid = np.arange(self.window)[None, :] >= (self.window - k)[:, None]
        with torch.no_grad():
            logits = self.estimator(torch.from_numpy(self._trans), torch.from_numpy(valid)).numpy()
        return np.where((logits >= 0.0) | (k == 0)[:, None], 1.0, -1.0).astype(np.float32)

    def _act(self, batch, start, deterministic):
        n = batch.shape[0]
        self._trans[start] = 0.0
        self._count[start] = 0
        moved = ~start  # none on the first call, so self._prev exists when used
        if moved.any():
            self._trans[moved, :-1] = self._trans[moved, 1:]
            self._trans[moved, -1] = transitions(self._prev[moved], batch[moved])
            self._count[moved] += 1
        self._prev = batch.copy()
        est = self.estimate()
        s = est if self.sign_override is None else np.asarray(self.sign_override(est), np.float32)
        self.last_estimate, self.last_sign = est, s
        if self.privileged:  # the estimate in omega's place in the teacher's input; no lift
            features = np.repeat(self._features[None], n, axis=0)
            features[:, :3] = s
            aug = self._observe(batch, features, self._bound)
            a, _ = self.base.predict(aug, episode_start=start, deterministic=deterministic)
            return np.asarray(a, np.float32).reshape(n, 3)
        lifted = batch.copy()
        lifted[:, N_OBS : N_OBS + 3] *= s  # the action the plant "saw", in the omega = +1 frame
        if self.mirror:  # g from the f channel of the f/g-swapped observation (second stack)
            both = np.concatenate([lifted, lifted[:, _SWAP_FG]])
            a2, _ = self.base.predict(
                both, episode_start=np.concatenate([start, start]), deterministic=deterministic
            )
            a2 = np.asarray(a2, np.float32)
            a = np.stack([a2[:n, 0], a2[n:, 0], a2[:n, 2]], axis=1)
        else:
            a, _ = self.base.predict(lifted, episode_start=start, deterministic=deterministic)
        return np.asarray(a, np.float32).reshape(n, 3) * s


def teacher_features(config: dict) -> tuple[np.ndarray, float]:
    """The privileged features (:func:`agents.vec_adapter.privileged_features`) at reset of a
    privileged teacher's training env, and its observation bound; refused unless that env is plain
    ``paper``, where the fault features never change."""
    from agents.vec_adapter import RiserSB3VecEnv, privileged_features, privileged_layout

    ekw = dict(config["env_kwargs"])
    if ekw.get("scenario") != "paper" or not set(ekw) <= {"scenario", "include_action", "episode_seconds"}:
        raise ValueError(
            f"base: a privileged teacher trained with env_kwargs={ekw!r}; allowed: one trained on "
            "scenario 'paper' with no other setting but include_action and episode_seconds (its "
            "fault features never change, so omega is the one to estimate)"
        )
    venv = RiserSB3VecEnv(1, **ekw)
    venv.seed(0)
    venv.reset()
    features = privileged_features(venv.venv.sim, privileged_layout(config))[0].copy()
    bound = float(np.max(venv.observation_space.high))
    venv.close()
    return features, bound


# ---- training (DAgger) ------------------------------------------------------------------------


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
    torch = _torch()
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
    from riser_gym.files import prepare_out_dir

    torch = _torch()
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
    from agents.train import machine_info

    cfg["wall_time_s"] = round(time.time() - t0, 1)
    cfg["machine"] = machine_info()
    _save(out, model, cfg)
    plot_history(out)
    return out


def _save(out: Path, model, cfg: dict) -> None:
    """estimator.pt (a state dict: tensors only) and config.json, each replaced atomically."""
    import io

    from riser_gym.files import atomic_write

    buf = io.BytesIO()
    _torch().save(model.state_dict(), buf)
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
