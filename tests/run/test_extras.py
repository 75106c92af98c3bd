"""lcom.run.extras: a part of an optional dependency that is missing is refused before any work, in one line
naming the install command. The missing module is simulated (find_spec, or sys.modules[name] = None)."""

import importlib.util
import subprocess
import sys

import pytest

from lcom.run import extras
from lcom.run.extras import MissingExtra


def _hide(monkeypatch, *missing):
    real = importlib.util.find_spec

    def find_spec(name, *a, **k):
        return None if any(name == m or name.startswith(m + ".") for m in missing) else real(name, *a, **k)

    monkeypatch.setattr(importlib.util, "find_spec", find_spec)


def test_installed_sees_a_module_without_importing_it_and_a_missing_parent_is_missing(monkeypatch):
    assert extras.installed("json") and not extras.installed("no_such_module_lcom")
    assert not extras.installed("no_such_parent_lcom.child")
    monkeypatch.setitem(sys.modules, "json_hidden_for_test", None)
    assert not extras.installed("json_hidden_for_test")


def test_require_names_the_extra_and_the_exact_install_command(monkeypatch):
    _hide(monkeypatch, "rerun")
    with pytest.raises(MissingExtra) as e:
        extras.require("rerun", "viz", "viz=rerun")
    assert str(e.value) == ("viz=rerun needs the 'viz' extra (rerun is not installed); "
                            'install it with: pip install -e ".[viz]"')
    extras.require("json", "viz", "anything")  # installed: nothing


@pytest.mark.parametrize("argv, launcher", [
    (["-m", "seed=0,1", "hydra/launcher=joblib"], "joblib"),
    (["-m", "hydra/launcher=ray", "+hydra.launcher.ray.init.num_cpus=2"], "ray"),
    (["-m", "hydra/launcher=submitit_local"], "submitit_local"),
    (["-m", "+experiment=paper"], "joblib"),  # the experiment's defaults pick joblib
    (["-m", "+experiment=paper", "hydra/launcher=basic"], "basic"),  # the command line wins
    (["-m", "+experiment=noise_ablation"], None),
    (["seed=1"], None),
    (["+experiment=nope"], None),  # Hydra names an unknown experiment itself
])
def test_launcher_of_reads_the_command_line_and_the_experiments_defaults(argv, launcher):
    assert extras.launcher_of(argv) == launcher


@pytest.mark.parametrize("argv, module", [
    (["-m", "hydra/launcher=joblib"], "hydra_plugins.hydra_joblib_launcher"),
    (["-m", "hydra/launcher=ray"], "hydra_plugins.hydra_ray_launcher"),
    (["-m", "hydra/launcher=submitit_slurm"], "hydra_plugins.hydra_submitit_launcher"),
    (["-m", "+experiment=paper"], "hydra_plugins.hydra_joblib_launcher"),
])
def test_a_launcher_without_the_launchers_extra_is_refused(monkeypatch, argv, module):
    extras.check_launcher(argv)  # installed here: nothing
    _hide(monkeypatch, module)
    with pytest.raises(MissingExtra, match=rf"needs the 'launchers' extra \({module} is not installed\); "
                                           r'install it with: pip install -e "\.\[launchers\]"'):
        extras.check_launcher(argv)
    extras.check_launcher(["-m", "hydra/launcher=basic"])  # Hydra's own


def test_the_refusal_names_the_argument_that_chose_the_launcher(monkeypatch):
    _hide(monkeypatch, "hydra_plugins.hydra_joblib_launcher")
    with pytest.raises(MissingExtra, match=r"^\+experiment=paper \(its hydra/launcher=joblib\) needs the 'launchers'"):
        extras.check_launcher(["-m", "+experiment=paper"])


def _run_without(module, code, timeout=180, cwd=None):
    """Run ``code`` in a fresh interpreter where ``import module`` fails as if it were not installed."""
    prog = f"import sys; sys.modules[{module!r}] = None\n" + code
    return subprocess.run([sys.executable, "-c", prog], capture_output=True, text=True, timeout=timeout, cwd=cwd)


def _one_line(r, says):
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and says in lines[0], r.stderr
    assert "Traceback" not in r.stderr


def test_record_and_viz_rerun_without_rerun_sdk_is_refused_before_the_run_directory_is_written(tmp_path):
    run_dir = tmp_path / "run"
    r = _run_without("rerun", "from lcom.__main__ import main; sys.exit(main(['env=grid', 'detector=simulated', "
                     f"'planner=greedy', 'tasks=1', 'record=true', 'viz=rerun', 'hydra.run.dir={run_dir}']))",
                     cwd=tmp_path)
    _one_line(r, 'viz=rerun needs the \'viz\' extra (rerun is not installed); install it with: pip install -e ".[viz]"')
    assert not run_dir.exists()  # no empty episodes.jsonl, no 0-byte .mcap


def test_run_itself_checks_the_extras_too(tmp_path, monkeypatch):
    """A multirun's job (or a script calling run) gets the same refusal before the directory is touched."""
    from lcom.run.app import run
    from lcom.run.config import compose

    _hide(monkeypatch, "rerun")
    with pytest.raises(MissingExtra, match=r'pip install -e "\.\[viz\]"'):
        run(compose(["env=grid", "detector=simulated", "planner=greedy", "tasks=1", "viz=rerun", "quiet=true"]),
            output_dir=str(tmp_path / "run"))
    assert not (tmp_path / "run").exists()


def test_the_server_without_pyzmq_is_one_line_naming_the_robot_extra():
    r = _run_without("zmq", "from lcom.tools.server.cli import main; sys.exit(main([]))")
    _one_line(r, 'python -m lcom.server needs the \'robot\' extra (zmq is not installed); '
                 'install it with: pip install -e ".[robot]"')


def test_a_multirun_with_a_missing_launcher_is_one_line(tmp_path):
    r = _run_without("hydra_plugins.hydra_joblib_launcher",
                     "from lcom.__main__ import main; sys.exit(main(['-m', 'env=grid', 'detector=simulated', "
                     f"'planner=greedy', 'tasks=1', 'seed=0,1', 'hydra/launcher=joblib', "
                     f"'hydra.sweep.dir={tmp_path}/sweep']))", cwd=tmp_path)
    _one_line(r, 'hydra/launcher=joblib needs the \'launchers\' extra')
    assert 'pip install -e ".[launchers]"' in r.stderr and not (tmp_path / "sweep").exists()
