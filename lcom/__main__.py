"""``python -m lcom [overrides...]`` runs a batch; ``python -m lcom plugins`` lists plugins.

Examples::

    python -m lcom                                   # the embedded default
    python -m lcom env=grid detector=simulated planner=greedy seed=3
    python -m lcom -m noise=static,dynamic_both seed=0,1,2   # Hydra multirun ablation
"""

from __future__ import annotations

import sys


#: errors that mean "the input is wrong": one line and exit code 2, no traceback
#: (LCOM_TRACEBACK=1 shows it). Raised inside Hydra's task function, where Hydra would
#: otherwise print its own traceback, so they are caught there.
def _user_errors() -> tuple[type[BaseException], ...]:
    from lcom.plugins import PluginError, PluginNotFoundError

    return (ValueError, TypeError, PluginError, PluginNotFoundError, FileNotFoundError)


def _fail(e: BaseException) -> None:
    import os

    if os.environ.get("LCOM_TRACEBACK"):
        raise e
    msg = " ".join(str(e).split()) or type(e).__name__
    print(f"error: {msg}", file=sys.stderr)
    sys.exit(2)


def _hydra_main() -> None:
    import hydra
    from hydra.core.hydra_config import HydraConfig

    from lcom.app import run
    from lcom.config import config_dir, register_schema

    register_schema()

    @hydra.main(version_base="1.3", config_path=config_dir(), config_name="config")
    def _main(cfg) -> None:
        try:
            run(cfg, output_dir=cfg.get("output_dir") or HydraConfig.get().runtime.output_dir)
        except _user_errors() as e:
            _fail(e)

    _main()


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["plugins"]:
        from lcom.plugins import get_plugin_host

        print(get_plugin_host().describe())
        return 0
    from lcom.app import ConfigError
    from lcom.plugins import PluginError, PluginNotFoundError

    try:
        _hydra_main()
    except (ConfigError, PluginError, PluginNotFoundError) as e:
        _fail(e)
    return 0


if __name__ == "__main__":
    sys.exit(main())
