"""``python -m lcom [overrides...]`` runs a batch; ``python -m lcom plugins`` lists plugins.

Examples::

    python -m lcom                                   # the embedded default
    python -m lcom env=grid detector=simulated planner=greedy seed=3
    python -m lcom -m noise=static,dynamic_both seed=0,1,2   # Hydra multirun ablation
"""

from __future__ import annotations

import sys

from lcom.plugin.host import get_plugin_host
from lcom.run.app import run
from lcom.run.cli import hydra_main


def _run(cfg) -> None:
    from hydra.core.hydra_config import HydraConfig

    run(cfg, output_dir=cfg.get("output_dir") or HydraConfig.get().runtime.output_dir)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["plugins"]:
        print(get_plugin_host().describe())
        return 0
    return hydra_main(_run, "config", argv)


if __name__ == "__main__":
    sys.exit(main())
