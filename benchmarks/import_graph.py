"""Import layers and circles of riser_gym, baselines and agents (every import, lazy ones too).

    python benchmarks/import_graph.py      # prints upward imports and circles; exit 1 if any

Layers, lowest first: riser_gym <- baselines <- agents.policy <- agents.training <- agents.bench
<- agents.studies <- agents.cli; ``agents`` (the package's face) may import agents.policy and
agents.bench. A ``from package import submodule`` counts as an import of the submodule only.
"""

from __future__ import annotations

import ast
import os
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LAYERS = (
    "riser_gym",
    "baselines",
    "agents.policy",
    "agents.training",
    "agents.bench",
    "agents.studies",
    "agents.cli",
)
FACE = {"agents": ("agents.policy", "agents.bench")}


def modules() -> dict[str, Path]:
    out = {}
    for top in ("riser_gym", "baselines", "agents"):
        for root, _, files in os.walk(ROOT / top):
            for f in files:
                if f.endswith(".py"):
                    p = Path(root) / f
                    name = ".".join(p.relative_to(ROOT).with_suffix("").parts)
                    out[name.removesuffix(".__init__")] = p
    return out


def graph(mods: dict[str, Path]) -> dict[str, set[str]]:
    def resolve(name: str) -> str | None:
        while name and name not in mods:
            name = name.rpartition(".")[0]
        return name or None

    g = defaultdict(set)
    for m, p in mods.items():
        for n in ast.walk(ast.parse(p.read_text())):
            if isinstance(n, ast.Import):
                targets = [a.name for a in n.names]
            elif isinstance(n, ast.ImportFrom) and n.module and n.level == 0:
                subs = [f"{n.module}.{a.name}" for a in n.names]
                targets = [s for s in subs if s in mods] or [n.module]
                targets += [n.module] if len(targets) < len(subs) else []
            else:
                continue
            for t in targets:
                r = resolve(t)
                if r and r != m and not m.startswith(r + "."):  # a module's own package: not an edge
                    g[m].add(r)
    return g


def layer(m: str) -> int:
    for i, name in enumerate(LAYERS):
        if m == name or m.startswith(name + "."):
            return i
    return -1


def upward(g) -> list[tuple[str, str]]:
    bad = []
    for a, targets in g.items():
        for b in targets:
            if a in FACE:
                ok = any(b == f or b.startswith(f + ".") for f in FACE[a])
            else:
                ok = layer(b) <= layer(a) or b == "agents" and layer(a) >= layer("agents.bench")
            if not ok:
                bad.append((a, b))
    return sorted(bad)


def circles(g) -> list[list[str]]:
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in g.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in list(g):
        if v not in index:
            visit(v)
    return out


def main() -> int:
    mods = modules()
    g = graph(mods)
    up, circ = upward(g), circles(g)
    for a, b in up:
        print(f"upward: {a} -> {b}")
    for c in circ:
        print("circle: " + " -> ".join(c))
    print(
        f"{len(mods)} modules, {sum(len(v) for v in g.values())} imports, {len(up)} upward, {len(circ)} circles"
    )
    return 1 if up or circ else 0


if __name__ == "__main__":
    sys.setrecursionlimit(10_000)
    sys.exit(main())
