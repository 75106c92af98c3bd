"""Training command of detector=hu on tiny synthetic shards: runs, resumes, honours negatives=false."""

import pytest

torch = pytest.importorskip("torch")

from lcom_plugins.detectors.hu import checkpoint as ck  # noqa: E402
from lcom_plugins.detectors.hu.synthetic import write_dataset  # noqa: E402
from lcom_plugins.detectors.hu.train import train  # noqa: E402

TINY = {"embed_dim": 8, "text_dim": 8, "widths": [4, 8, 8, 8], "visual_dim": 8, "fuse_dim": 8}


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return write_dataset(tmp_path_factory.mktemp("syn"), n_train=24, n_val=8, n_test=8, seed=0)


def _cfg(data, **kw):
    c = {"data": str(data), "epochs": 1, "batch_size": 8, "num_threads": 1, "checkpoint_every": 2,
         "limit_val": 8, "model": TINY, "progress_interval": 60}
    c.update(kw)
    return c


def test_train_writes_a_loadable_model_and_resumes(data, tmp_path):
    out = tmp_path / "run"
    path = train(_cfg(data), str(out))
    model, vocab, size, meta = ck.load(path)
    assert size == (48, 64) and meta["negatives"] is True and meta["steps"] == 3 and meta["n_train"] == 24
    assert "ball" in vocab.index and "red" in vocab.index
    # same folder, more epochs: continues from last.pt instead of starting over
    train(_cfg(data, epochs=2), str(out))
    raw = ck.load_raw(out / "last.pt")
    assert raw["progress"]["global_step"] == 6 and raw["progress"]["epoch"] == 2
    assert len(raw["progress"]["history"]) == 2


def test_resumed_run_equals_an_uninterrupted_one(data, tmp_path):
    a = tmp_path / "a"
    train(_cfg(data, epochs=2, seed=3), str(a))
    b = tmp_path / "b"
    train(_cfg(data, epochs=2, seed=3, max_minutes=1e-9), str(b))  # "killed" after its first step
    assert ck.load_raw(b / "last.pt")["progress"]["global_step"] == 1
    train(_cfg(data, epochs=2, seed=3), str(b))  # the same command again picks up from last.pt
    sa, sb = ck.load_raw(a / "model.pt")["state_dict"], ck.load_raw(b / "model.pt")["state_dict"]
    for k in sa:
        assert torch.allclose(sa[k].float(), sb[k].float(), atol=1e-5), k


def test_without_negatives_trains_on_positives_only(data, tmp_path):
    path = train(_cfg(data, negatives=False), str(tmp_path / "noneg"))
    meta = ck.load(path)[3]
    assert meta["negatives"] is False and 0 < meta["n_train"] < 24


def test_lcom_train_app_dispatches_by_detector_name(data, tmp_path):
    from hydra import compose, initialize_config_dir

    from lcom import train as app
    from lcom.config import config_dir

    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        cfg = compose("train", overrides=["detector=hu", f"train.data={data}", "train.epochs=1",
                                          "train.batch_size=8", "train.num_threads=1", "train.limit_val=8",
                                          *[f"train.model.{k}={v}" for k, v in TINY.items()]])
    assert cfg.train.negatives is True  # conf/train/hu.yaml was chosen from detector=hu
    path = app.run(cfg, out_dir=str(tmp_path / "app"))
    assert ck.load(path)[3]["n_train"] == 24


def test_a_detector_without_training_is_refused():
    from lcom.train import NotTrainableError, trainer_for

    with pytest.raises(NotTrainableError, match="no training command"):
        trainer_for("simulated")
