"""lcom.run.cli in process: a user error is one line on stderr and exit code 2 (the commands' own tests, in
tests/run/test_app.py and tests/run/test_config.py, run them as subprocesses)."""

import pytest

from lcom.plugin.host import PluginNotFoundError
from lcom.run import cli


def exits_with(capsys, fn, *args):
    with pytest.raises(SystemExit) as e:
        fn(*args)
    err = capsys.readouterr().err
    return e.value.code, err


def test_fail_prints_one_line_and_exits_2(capsys, monkeypatch):
    monkeypatch.delenv("LCOM_TRACEBACK", raising=False)
    code, err = exits_with(capsys, cli.fail, ValueError("bad value\n  on two lines"))
    assert code == 2 and err == "error: bad value on two lines\n"
    code, err = exits_with(capsys, cli.fail, ValueError(""))
    assert err == "error: ValueError\n"  # no message: the type names the problem


def test_lcom_traceback_re_raises(monkeypatch):
    monkeypatch.setenv("LCOM_TRACEBACK", "1")
    with pytest.raises(ValueError, match="boom"):
        cli.fail(ValueError("boom"))


def test_one_line_errors_turns_user_errors_into_fail_and_passes_the_rest(capsys, monkeypatch):
    monkeypatch.delenv("LCOM_TRACEBACK", raising=False)

    @cli.one_line_errors
    def task(exc=None, value=7):
        if exc is not None:
            raise exc
        return value

    assert task(value=3) == 3
    for exc in (ValueError("v"), TypeError("t"), FileNotFoundError("f"), PluginNotFoundError("p")):
        code, err = exits_with(capsys, task, exc)
        assert code == 2 and err.startswith("error: ")
    with pytest.raises(KeyError):  # a bug, not a user error: a traceback
        task(KeyError("k"))
    assert task.__name__ == "task"


def test_check_overrides_fails_on_a_bad_key_type_or_value_and_passes_good_ones(capsys, monkeypatch):
    monkeypatch.delenv("LCOM_TRACEBACK", raising=False)
    cli.check_overrides(["env=grid", "detector=simulated", "planner=greedy", "seed=3"])  # fine: returns
    cli.check_overrides(["--help"])  # Hydra's flags are Hydra's
    cli.check_overrides(["-m", "seed=0,1"])  # and so is a multirun
    code, err = exits_with(capsys, cli.check_overrides, ["nope=1"])
    assert code == 2 and "nope" in err and err.count("\n") == 1 and "--help lists the groups" in err
    code, err = exits_with(capsys, cli.check_overrides, ["detector=nope"])
    assert code == 2 and "nope" in err and "simulated" in err and err.count("\n") == 1  # the installed ones
    code, err = exits_with(capsys, cli.check_overrides, ["env=grid", "env.width=-5"])
    assert code == 2 and "env.width must be an integer" in err
    code, err = exits_with(capsys, cli.check_overrides, ["detector=hu", "train.epochs=0"], "train")
    assert code == 2 and "train.epochs must be an integer >= 1" in err
    code, err = exits_with(capsys, cli.check_overrides, ["detector=hu", "train.device=gpu"], "train")
    assert code == 2 and "train.device must be auto, cpu, cuda or cuda:N, got 'gpu'" in err and err.count("\n") == 1


class HydraLikeError(Exception):
    pass


def _chained(outer: str, inner: str) -> Exception:
    e = HydraLikeError(outer)
    e.__cause__ = HydraLikeError(inner)
    return e


@pytest.mark.parametrize("error, line", [
    (HydraLikeError("In 'config': Could not find 'detector/nope'\n\nAvailable options in 'detector':\n\thu\n\tvild\n"
                    "Config search path:\n\tprovider=hydra"),
     "In 'config': Could not find 'detector/nope'; Available options in 'detector': hu, vild"),
    (_chained("Error merging override env.width=x",
              "Value 'x' could not be converted to Integer\n    full_key: env.width\n    object_type=GridConfig"),
     "Error merging override env.width=x; Value 'x' could not be converted to Integer; full_key: env.width"),
    # an option list in the middle, a sentence's full stop, Hydra's hint line
    (HydraLikeError("Could not override 'planner'.\nAvailable options in 'planner':\n\tgreedy\n\tpouct\n"
                    "Use +planner=x to add.\nSet the environment variable HYDRA_FULL_ERROR=1 for a complete stack trace."),
     "Could not override 'planner'; Available options in 'planner': greedy, pouct; Use +planner=x to add"),
])
def testcomposition_messages_become_one_line_with_the_options_as_a_list(error, line):
    assert cli.composition_message(error) == line
