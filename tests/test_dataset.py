"""``riser-gym dataset``: a small Minari dataset of AdaptiveFTC roll-outs, loaded back with
``minari.load_dataset``: reference scores, env spec and the hidden variables in the step infos."""

import numpy as np
import pytest

minari = pytest.importorskip("minari")
pytest.importorskip("jax")  # minari[create]
pytest.importorskip("h5py")  # minari[hdf5]


def test_dataset_round_trip(tmp_path, monkeypatch):
    from agents.cli import main

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "unused"))
    out = tmp_path / "datasets"
    assert (
        main(
            [
                "dataset",
                "--controller",
                "ftc",
                "--scenario",
                "paper",
                "--episodes",
                "2",
                "--seconds",
                "3",
                "--ref-episodes",
                "1",
                "--out",
                str(out),
                "--no-progress",
            ]
        )
        == 0
    )
    import os

    assert os.environ["MINARI_DATASETS_PATH"] == str(out.resolve())
    ds = minari.load_dataset("riser/paper/ftc-v0")
    assert ds.total_episodes == 2 and ds.total_steps == 2 * 50
    meta = ds.storage.metadata
    assert meta["ref_min_score"] < meta["ref_max_score"]  # ZeroControl < the best shipped controller
    assert ds.recover_environment().spec.kwargs == {
        "scenario": "paper",
        "include_action": True,
        "episode_seconds": 3.0,
    }
    from baselines.controllers import FTC_PARAMS

    k0 = np.broadcast_to(np.asarray(FTC_PARAMS["tuned"].k0, float), (3,))
    for ep in ds.iterate_episodes():
        assert ep.observations.shape == (51, 15) and ep.actions.shape == (50, 3)
        assert np.all(np.abs(ep.actions) <= 1)
        info = ep.infos
        for k in ("omega", "fault_u_h", "fault_u_f", "nussbaum_k"):
            assert info[k].shape == (51, 3), k
        assert np.all(np.abs(info["omega"]) == 1)
        assert np.array_equal(info["nussbaum_k"][0], k0) and np.all(np.isfinite(info["nussbaum_k"]))
        assert not np.allclose(info["nussbaum_k"][-1], info["nussbaum_k"][0])  # it adapts
    # a second run with the same id is refused unless --force
    assert (
        main(
            [
                "dataset",
                "--episodes",
                "1",
                "--seconds",
                "1",
                "--ref-episodes",
                "1",
                "--out",
                str(out),
                "--no-progress",
            ]
        )
        == 2
    )
