"""``python -m lcom [overrides...]`` runs a batch; ``python -m lcom plugins`` lists plugins.

Examples::

    python -m lcom                                   # the embedded default
    python -m lcom env=grid detector=simulated planner=greedy seed=3
    python -m lcom -m noise=static,dynamic_both seed=0,1,2   # Hydra multirun ablation
"""

from __future__ import annotations

import sys


def _hydra_main(argv: list[str]) -> None:
    import hydra
    from hydra.core.hydra_config import HydraConfig

    from lcom.run.app import run
    from lcom.run.cli import one_line_errors
    from lcom.run.config import config_dir, register_schema

    register_schema()

    @hydra.main(version_base="1.3", config_path=config_dir(), config_name="config")
    @one_line_errors
    def _main(cfg) -> None:
        run(cfg, output_dir=cfg.get("output_dir") or HydraConfig.get().runtime.output_dir)

    saved = sys.argv
    sys.argv = [saved[0] if saved else "lcom", *argv]  # Hydra parses sys.argv: run what main() was given
    try:
        _main()
    finally:
        sys.argv = saved


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["plugins"]:
        from lcom.run.plugins import get_plugin_host

        print(get_plugin_host().describe())
        return 0
    from lcom.run.cli import check_overrides, fail, user_errors

    try:
        check_overrides(argv)
        _hydra_main(argv)
    except user_errors() as e:  # raised outside the task function (schema registration, plugin loading)
        fail(e)
    return 0


if __name__ == "__main__":
    sys.exit(main())
