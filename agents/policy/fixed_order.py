"""Batch-invariant, fixed-order inference for the trained agents (the benchmark's).

torch's CPU kernels pick their reduction order by the shape of the call (a matrix-vector product
for one observation, blocked matrix products for a batch) and by the CPU (AVX2 or AVX-512), so one
observation's action depends, in its last bits, on how many others were in the batch and on the
machine; over a 200 s episode those bits grow into visible differences. Under :class:`FixedOrder`
the operations whose result depends on an order are computed here instead, row by row:

* ``linear`` (every ``nn.Linear``): float32 inputs and weights are widened to float64, where each
  product is exact, and summed in input order (i = 0, 1, ...) per output; the bias is added last
  and the sum rounded to float32. With exact products a fused multiply-add gives the same sum, so
  the result does not depend on the CPU's vector width or FMA either;
* ``tanh`` and ``sigmoid`` (activations and SAC's squashing): float64 from ``exp``, element by
  element, rounded to the input's dtype;
* ``lstm`` (one layer, one direction: the recurrent agents): the gates from the same sums, the
  cell state in float64;
* ``sum`` over one dimension of a 3-d tensor (the sign estimator's pooling): in index order.

Every other operation is elementwise and exactly rounded (ReLU, clipping, scaling, the frozen
observation normalisation), so an agent's action for a row depends on that row alone: the
benchmark's one-episode and batched paths give the same rows, bit for bit, on any batch size.
The actions differ from plain torch inference in the last bits (that is the point); the default
inference of :func:`agents.load` is unchanged. Cost: ``benchmarks/benchmark_speed.py`` measures it.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=False)
def _linear64(x, wt, b):
    """(n, k) float64 @ (k, m) float64 + b (m,) with a fixed order per output; float64 out."""
    n, k = x.shape
    m = wt.shape[1]
    out = np.empty((n, m))
    acc = np.empty(m)
    for r in range(n):
        for j in range(m):
            acc[j] = 0.0
        for i in range(k):
            xi = x[r, i]
            for j in range(m):
                acc[j] += xi * wt[i, j]
        for j in range(m):
            out[r, j] = acc[j] + b[j]
    return out


@numba.njit(cache=False)
def _tanh64(x):
    out = np.empty_like(x)
    flat, o = x.ravel(), out.ravel()
    for i in range(flat.size):  # from exp (a scalar libm call per element), not a vectorised tanh
        e = np.exp(2.0 * flat[i])
        o[i] = 1.0 - 2.0 / (e + 1.0)
    return out


@numba.njit(cache=False)
def _sigmoid64(x):
    out = np.empty_like(x)
    flat, o = x.ravel(), out.ravel()
    for i in range(flat.size):
        o[i] = 1.0 / (1.0 + np.exp(-flat[i]))
    return out


@numba.njit(cache=False)
def _sum_axis1(x):
    """(a, b, c) -> (a, c), summed over b in index order (float64)."""
    a, nb, c = x.shape
    out = np.zeros((a, c))
    for i in range(a):
        for j in range(nb):
            for k in range(c):
                out[i, k] += x[i, j, k]
    return out


@numba.njit(cache=False)
def _lstm_step(gates, c):
    """One LSTM cell update from the gate pre-activations (n, 4H) (order i, f, g, o) and the cell
    state c (n, H), all float64: (h, c)."""
    n, H = c.shape
    h_new = np.empty((n, H))
    c_new = np.empty((n, H))
    for r in range(n):
        for j in range(H):
            i = 1.0 / (1.0 + np.exp(-gates[r, j]))
            f = 1.0 / (1.0 + np.exp(-gates[r, H + j]))
            g = 1.0 - 2.0 / (np.exp(2.0 * gates[r, 2 * H + j]) + 1.0)
            o = 1.0 / (1.0 + np.exp(-gates[r, 3 * H + j]))
            c_new[r, j] = f * c[r, j] + i * g
            h_new[r, j] = o * (1.0 - 2.0 / (np.exp(2.0 * c_new[r, j]) + 1.0))
    return h_new, c_new


def _np64(t):
    return t.detach().cpu().numpy().astype(np.float64)


class _Weights:
    """float64 transposed weights and biases, converted once per parameter version."""

    def __init__(self):
        self._cache: dict = {}

    def get(self, w, b):
        key = (id(w), w._version, None if b is None else (id(b), b._version))
        hit = self._cache.get(key)
        if hit is None or hit[0] is not w:
            wt = np.ascontiguousarray(_np64(w).T)
            bb = np.zeros(wt.shape[1]) if b is None else _np64(b)
            hit = self._cache[key] = (w, b, wt, bb)  # w, b kept: their ids stay theirs
        return hit[2], hit[3]


_WEIGHTS = _Weights()


def _linear(x, w, b=None):
    """float64 result of ``x @ w.T + b`` (x: any leading shape) as a numpy array."""
    wt, bb = _WEIGHTS.get(w, b)
    x64 = _np64(x)
    lead = x64.shape[:-1]
    return _linear64(np.ascontiguousarray(x64.reshape(-1, x64.shape[-1])), wt, bb).reshape(*lead, wt.shape[1])


def _mode_class():
    import torch
    from torch.overrides import TorchFunctionMode

    F = torch.nn.functional

    def like(arr, ref):
        return torch.from_numpy(np.ascontiguousarray(arr).astype(np.dtype(str(ref.dtype).split(".")[-1])))

    def linear(x, w, b=None):
        return like(_linear(x, w, b), x)

    def lstm(inp, hx, params, has_biases, num_layers, dropout, train, bidirectional, batch_first):
        if num_layers != 1 or bidirectional or train or not has_biases or len(params) != 4:
            return None
        w_ih, w_hh, b_ih, b_hh = params
        x = inp.transpose(0, 1) if batch_first else inp  # (T, N, in)
        h, c = _np64(hx[0][0]), _np64(hx[1][0])
        outs = []
        for t in range(x.shape[0]):
            gates = _linear(x[t], w_ih, b_ih) + _linear(torch.from_numpy(h), w_hh, b_hh)
            h, c = _lstm_step(gates, c)
            h = h.astype(np.float32).astype(np.float64)  # the state is carried in float32, as torch's
            c = c.astype(np.float32).astype(np.float64)
            outs.append(h)
        out = like(np.stack(outs), inp)
        if batch_first:
            out = out.transpose(0, 1)
        return out, like(h[None], inp), like(c[None], inp)

    def reduce_sum(x, dim=None, keepdim=False, dtype=None):
        if dtype is not None or x.dim() != 3 or not isinstance(dim, int) or dim % 3 != 1:
            return None
        out = like(_sum_axis1(_np64(x)), x)
        return out.unsqueeze(1) if keepdim else out

    unary = {"tanh": _tanh64, "sigmoid": _sigmoid64}
    handlers = {F.linear: linear, torch.lstm: lstm, torch.sum: reduce_sum, torch.Tensor.sum: reduce_sum}
    for name, kernel in unary.items():
        for fn in (getattr(torch, name), getattr(torch.Tensor, name), getattr(F, name, None)):
            if fn is not None:
                handlers[fn] = lambda x, _k=kernel: like(_k(_np64(x)), x)

    class Mode(TorchFunctionMode):
        def __torch_function__(self, func, types, args=(), kwargs=None):
            kwargs = kwargs or {}
            h = handlers.get(func)
            if h is not None and not torch.is_grad_enabled():
                try:
                    r = h(*args, **kwargs)
                except TypeError:  # a call form not handled here
                    r = None
                if r is not None:
                    return r
            return func(*args, **kwargs)

    return Mode


_MODE: list = []


def fixed_order():
    """A context manager: torch inference under it is batch-invariant (module doc); gradients off."""
    import contextlib

    import torch

    if not _MODE:
        _MODE.append(_mode_class())
    stack = contextlib.ExitStack()
    stack.enter_context(torch.no_grad())
    stack.enter_context(_MODE[0]())
    return stack


class FixedOrderPolicy:
    """A trained agent whose ``predict`` runs under :func:`fixed_order` (every other attribute is
    the agent's): what the benchmark, ``agents.evaluate``, the sweep and the datasets run."""

    def __init__(self, agent):
        self.agent = agent
        if hasattr(agent, "incremental"):  # the sign estimator embeds each transition once
            agent.incremental = True

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        with fixed_order():
            return self.agent.predict(
                obs, state=state, episode_start=episode_start, deterministic=deterministic
            )

    def reset(self, *args, **kwargs):
        return self.agent.reset(*args, **kwargs)

    def __getattr__(self, name):
        if name == "agent":
            raise AttributeError(name)
        return getattr(self.agent, name)
