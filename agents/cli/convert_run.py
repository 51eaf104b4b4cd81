"""``riser-gym convert-run``."""

from __future__ import annotations

from agents.cli.common import command


def run(a):
    from agents.training.run_state import convert_legacy_run

    out = convert_legacy_run(a.run, a.out, trust_pickle=a.trust_pickle)
    print(f"converted {a.run} -> {out} (policy.safetensors, normalization.json, config.json)")


def add(sub) -> None:
    c = command(
        sub,
        "convert-run",
        "convert a legacy pickle-based run folder (model.zip, vecnormalize.pkl) to the safe format",
    )
    c.add_argument("run", metavar="LEGACY_DIR", help="the legacy run folder")
    c.add_argument("--out", required=True, metavar="NEW_DIR", help="new folder for the converted run")
    c.add_argument(
        "--trust-pickle",
        action="store_true",
        help="required: reading the legacy files unpickles them, which can run code from that folder",
    )
    c.set_defaults(fn=run)
