"""Wall time of ``python -m lcom --help`` (target ≤ 2 s), against baselines measured in the same run.

    python benchmarks/bench_help.py [--repeats 3] [--hydra]

Each command runs in a fresh subprocess ``--repeats`` times; the best wall
time is printed (the least disturbed by other work on the machine), with its
ratio to the interpreter's start (``python -c pass``) and to
``python -m lcom plugins`` (the plugin host alone: every installed plugin
imported). ``--hydra`` also times Hydra's own rendering of the same help
template (``hydra.main(...)`` with ``--help``, bypassing
:func:`lcom.run.cli.help_text`), once: it deep-copies the config repository
once per config group and prints the detectors' fitted arrays.
Also printed: the help page's line count (target ≤ 150).
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time

HYDRA_OWN = (
    "import sys, hydra; from lcom.run.config import config_dir, register_schema; register_schema(); "
    "hydra.main(version_base='1.3', config_path=config_dir(), config_name='config')(lambda cfg: None)()"
)


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def wall(cmd: list[str], repeats: int) -> tuple[float, float, str]:
    """The best wall time and the best CPU time (user + system) of ``cmd`` over ``repeats`` runs, and its stdout."""
    best, best_cpu, out = float("inf"), float("inf"), ""
    env = {**os.environ, "HF_HUB_OFFLINE": "1"}
    for _ in range(repeats):
        t, c = time.perf_counter(), _cpu()
        p = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True)
        best, best_cpu = min(best, time.perf_counter() - t), min(best_cpu, _cpu() - c)
        out = p.stdout
    return best, best_cpu, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--hydra", action="store_true", help="also time Hydra's own --help (slow)")
    a = ap.parse_args()
    py = sys.executable
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores (CPU time is the wall time of an idle "
          "machine: each command runs on one core)")
    start, start_cpu, _ = wall([py, "-c", "pass"], a.repeats)
    plugins, plugins_cpu, _ = wall([py, "-m", "lcom", "plugins"], a.repeats)
    helped, helped_cpu, text = wall([py, "-m", "lcom", "--help"], a.repeats)
    print(f"python -c pass          wall {start:6.2f} s  cpu {start_cpu:6.2f} s")
    print(f"python -m lcom plugins  wall {plugins:6.2f} s  cpu {plugins_cpu:6.2f} s")
    print(f"python -m lcom --help   wall {helped:6.2f} s  cpu {helped_cpu:6.2f} s  ({helped_cpu / plugins_cpu:.2f}x "
          f"plugins' cpu; target <= 2 s); {len(text.splitlines())} lines (target <= 150)")
    if a.hydra:
        own, own_cpu, own_text = wall([py, "-c", HYDRA_OWN, "--help"], 1)
        print(f"Hydra's own --help      wall {own:6.2f} s  cpu {own_cpu:6.2f} s  ({own_cpu / helped_cpu:.1f}x ours' "
              f"cpu); {len(own_text.splitlines())} lines")


if __name__ == "__main__":
    main()
