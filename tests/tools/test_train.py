"""lcom.tools.train: the training command's dispatch by detector name, its paths and its errors (no model is trained:
the trainable detector's train_from_config is replaced by a recorder)."""

import os
import sys

import pytest
from omegaconf import OmegaConf

from lcom.plugin.host import PluginNotFoundError, get_plugin_host
from lcom.tools import train as app


@pytest.fixture
def recorder(monkeypatch):
    """hu's train_from_config replaced: records (train_cfg, out_dir), returns out_dir/model.pt."""
    calls = []

    def fake(cfg, out_dir):
        calls.append((cfg, out_dir))
        return os.path.join(out_dir, "model.pt")

    monkeypatch.setattr(get_plugin_host().detectors.get("hu").factory, "train_from_config", staticmethod(fake))
    return calls


def test_trainer_for_finds_a_detectors_training_function_or_says_it_has_none(recorder):
    reg = get_plugin_host().detectors.get("hu")
    assert app.trainer_for("hu") is reg.factory.train_from_config
    sim = get_plugin_host().detectors.get("simulated")
    with pytest.raises(app.NotTrainableError) as e:
        app.trainer_for("simulated")
    assert str(e.value).startswith(f"detector 'simulated' ({sim.source}) has no training command; trainable")
    assert isinstance(e.value, ValueError)  # a user error: one line, exit 2
    with pytest.raises(PluginNotFoundError, match="unknown detector 'nope'"):
        app.trainer_for("nope")


def test_absolute_outside_hydra_is_relative_to_the_working_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert app._absolute("data/x") == str(tmp_path / "data" / "x")
    assert app._absolute("/abs/x") == "/abs/x"


def test_run_passes_absolute_paths_and_the_output_folder(recorder, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    cfg = OmegaConf.create({"detector": {"name": "hu"}, "epochs": 3,
                            "train": {"data": "d/set", "export": "e.onnx", "out": None, "epochs": "${epochs}"}})
    path = app.run(cfg, out_dir="/runs/a")
    assert path == "/runs/a/model.pt" and capsys.readouterr().out == "trained hu: /runs/a/model.pt\n"
    (train_cfg, out_dir), = recorder
    assert out_dir == "/runs/a" and isinstance(train_cfg, dict)
    assert train_cfg == {"data": str(tmp_path / "d" / "set"), "export": str(tmp_path / "e.onnx"), "out": None,
                         "epochs": 3}  # resolved, paths from where the command was run
    cfg.train.out = "mine"  # train.out wins over the run directory
    assert app.run(cfg, out_dir="/runs/a") == str(tmp_path / "mine" / "model.pt")
    assert recorder[-1][1] == str(tmp_path / "mine") and recorder[-1][0]["out"] == "mine"
    cfg.train = {"data": "", "other": "x"}  # no data / export / out: left as they are
    app.run(cfg, out_dir="/runs/b")
    assert recorder[-1] == ({"data": "", "other": "x"}, "/runs/b")


def test_run_refuses_a_detector_without_training():
    cfg = OmegaConf.create({"detector": {"name": "simulated"}, "train": {}})
    with pytest.raises(app.NotTrainableError, match="no training command"):
        app.run(cfg, out_dir="/nowhere")


def test_main_composes_the_train_config_and_dispatches_in_process(recorder, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", ["lcom.tools.train", "detector=hu", "train.data=ds", "train.epochs=1",
                                      f"hydra.run.dir={tmp_path / 'run'}"])
    app.main()
    (train_cfg, out_dir), = recorder
    assert out_dir == str(tmp_path / "run")  # Hydra's run directory when train.out is not given
    assert train_cfg["data"] == str(tmp_path / "ds") and train_cfg["epochs"] == 1
    assert train_cfg["negatives"] is True  # the hu plugin's train config, chosen from detector=hu
    assert capsys.readouterr().out.strip().endswith(f"trained hu: {tmp_path / 'run' / 'model.pt'}")


def test_main_errors_are_one_line_and_exit_2(recorder, tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("LCOM_TRACEBACK", raising=False)
    says = "Could not find 'train/simulated'"  # a detector without a train config: refused before training
    monkeypatch.setattr(sys, "argv", ["lcom.tools.train", "detector=simulated", f"hydra.run.dir={tmp_path / 'run'}"])
    with pytest.raises(SystemExit) as e:
        app.main()
    assert e.value.code == 2 and recorder == []
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and says in err
