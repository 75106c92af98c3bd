"""Mutation score of lcom/: the share of mutants the tests kill, per module and overall.

Drives mutmut 3 (``pip install -e ".[dev,mutation]"``) **one module at a time, against a mapped subset
of the tests**: a module is named by its path under lcom/ without ``.py`` (``model/belief``); it is
mutated and judged by its mirror test file, tests/model/test_belief.py, + tests/model/test_mutations.py,
and so on (``TESTS`` below; ``--tests`` overrides it). Running the whole suite (~465 tests, ~200 s) for every module would cost minutes per
module before the first mutant; a module's mirror test file is where its tests belong (tests/ mirrors
the package), so a mutant that only a far-away integration test notices counts here as a survivor.
Within the subset mutmut runs, for each mutant, only the tests that call the mutated function.

Each module runs in its own scratch copy, ``--workdir``/<module>/ (lcom/, tests/ and the tree the tests read copied, and the
project's pyproject.toml with a generated ``[tool.mutmut]`` table), so the checkout is never touched:
mutmut writes its mutated tree under that folder's mutants/; ``lcom_plugins`` and ``lcom_conf`` come
from the editable install as usual. The script checks that lcom/ is byte-identical after the run.

The score counts a mutant as killed when a test fails on it or it runs past the per-mutant timeout
(an infinite loop is detected); "no tests" (no mapped test calls the function) counts as a survivor.
mutmut does not mutate decorated functions (``@property``, ``@cached_property``, ...), module-level
constants or class bodies, so those lines are outside the score.

``--sample N --seed S`` tests a seeded random subset of N mutants per module instead of all of them and
prints the estimated share with its binomial standard error (finite-population corrected).

    .venv/bin/python benchmarks/mutation_score.py                       # the core modules that carry the math
    .venv/bin/python benchmarks/mutation_score.py --modules model/belief model/fan   # some modules
    .venv/bin/python benchmarks/mutation_score.py --modules all --sample 40 --seed 0 --json out.json

One mutmut worker (``--max-children 1``); run it with OMP_NUM_THREADS=1 on a shared machine.
"""

from __future__ import annotations

import argparse
import ast
import hashlib
import json
import math
import os
import random
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CORE = [f"model/{m}" for m in ("belief", "fan", "grid", "noise", "evidence", "observation_model", "projection",
                                "camera", "metrics", "navigation", "hints", "problem", "actions")] + ["run/episode", "run/agent"]

# Modules whose tests live under another name than their mirror tests/<layer>/test_<module>.py, or that need
# a neighbour's.
TESTS: dict[str, list[str]] = {
    "detect/mask_detector": ["tests/detect/test_mask_detector.py", "tests/model/test_projection.py",
                             "tests/model/test_registration.py", "tests/tools/test_stats.py"],
    "detect/calibration": ["tests/tools/test_stats.py"],
    "detect/detection_data": ["tests/detect/test_detection_data.py", "tests/tools/test_stats.py"],
    "plugin/reference": ["tests/plugin/test_reference.py", "tests/run/test_episode.py"],
    "plugin/interfaces": ["tests/plugin/test_interfaces.py", "tests/plugin/test_conformance.py",
                          "tests/run/test_multi_target.py"],
    "plugin/testing": ["tests/plugin/test_conformance.py"],
    "plugin/hookspecs": ["tests/plugin/test_host.py", "tests/plugin/test_public_api.py"],
    "tools/train": ["tests/tools/test_train.py", "tests/detectors/test_hu_train.py"],
    "detect/text": ["tests/detect/test_text.py", "tests/detectors/test_hu_model.py",
                    "tests/detectors/test_vild_backends.py"],
    "__main__": ["tests/run/test_main.py"],  # tests/run/test_app.py runs `python -m lcom` in subprocesses only
    "tools/replay": ["tests/run/test_recording.py", "tests/tools/test_rosbag.py"],  # tested with the logs it reads
    # the evidence model's likelihood sits beside the LCOM; correlated looks are its own file's subject
    "model/observation_model": ["tests/model/test_observation_model.py", "tests/model/test_evidence.py",
                                "tests/model/test_correlated_observation.py"],
    # repeated looks and several targets are episodes too
    "run/episode": ["tests/run/test_episode.py", "tests/run/test_repeat_looks.py", "tests/run/test_multi_target.py"],
    # one image, several expressions (detect_many), a correlated object's looks, the scripted planner of replays
    "run/agent": ["tests/run/test_agent.py", "tests/run/test_multi_target.py", "tests/plugin/test_detect_many.py",
                  "tests/model/test_correlated_observation.py"],
    "model/factored": ["tests/model/test_factored.py", "tests/run/test_multi_target.py"],
    # the server's parts are tested together, through SearchServer and a socket
    **{f"tools/server/{m}": ["tests/tools/test_server.py"]
       for m in ("address", "cli", "client", "loop", "protocol", "schema", "session")},
    "model/correlation": ["tests/model/test_correlation.py", "tests/model/test_correlated_observation.py"],
    "model/expressions": ["tests/run/test_multi_target.py"],
}
ALWAYS = ["tests/model/test_mutations.py"]
TREE = ["plugins", "examples", "docs", "conf"]  # copied beside lcom/ and tests/, never mutated
SKIP = {"__init__"}

KILLED = {"killed", "timeout", "segfault", "suspicious"}  # the tests noticed (failed, hung or crashed)

# Collect mutmut's verdicts and each non-killed mutant's diff, inside a module's scratch folder.
_COLLECT = r"""
import json, sys
from mutmut.mutation.data import SourceFileMutationData
from mutmut.mutation.diff_apply import get_diff_for_mutant
from mutmut.stats import status_by_exit_code
from mutmut.utils.format_utils import orig_function_and_class_names_from_key
path = sys.argv[1]
m = SourceFileMutationData(path=path)
m.load()
out = []
for name, code in m.exit_code_by_key.items():
    status = status_by_exit_code[code]
    fn, cls = orig_function_and_class_names_from_key(name)
    row = {"name": name, "status": status, "function": fn.rpartition(".")[-1], "class": cls}
    row["diff"] = get_diff_for_mutant(name, path=path)
    out.append(row)
json.dump(out, sys.stdout)
"""

# Generate the mutants without testing them (for --sample): mutmut's own first phase of `run`.
_GENERATE = r"""
import contextlib, json, sys
from mutmut.__main__ import copy_also_copy_files, copy_src_dir, create_mutants, setup_source_paths
from mutmut.mutation.data import SourceFileMutationData
from mutmut.mutation.trampoline import set_mutant_under_test
with contextlib.redirect_stdout(sys.stderr):  # mutmut reports its copying on stdout; stdout carries the JSON
    set_mutant_under_test("mutant_generation")
    copy_src_dir(); copy_also_copy_files(); setup_source_paths(); create_mutants(1)
    m = SourceFileMutationData(path=sys.argv[1]); m.load()
json.dump(sorted(m.exit_code_by_key), sys.stdout)
"""


def modules_of_the_core() -> list[str]:
    """Every module of lcom/ by its path without ``.py`` (``model/belief``), the packages' ``__init__`` and the
    ``python -m lcom.<tool>`` shims (one line each) left out."""
    out = []
    for p in sorted((ROOT / "lcom").rglob("*.py")):
        rel = p.relative_to(ROOT / "lcom").with_suffix("").as_posix()
        shim = p.parent == ROOT / "lcom" and "run_module(" in p.read_text()
        if p.stem not in SKIP and "__pycache__" not in p.parts and not shim:
            out.append(rel)
    return out


def tests_for(module: str) -> list[str]:
    layer, _, stem = module.rpartition("/")
    mirror = f"tests/{layer}/test_{stem}.py" if layer else f"tests/test_{stem}.py"
    tests = list(TESTS.get(module, [mirror] if (ROOT / mirror).exists() else []))
    return tests + [t for t in ALWAYS if t not in tests]


def _toml_list(xs) -> str:
    return "[" + ", ".join(json.dumps(str(x)) for x in xs) + "]"


def prepare(work: Path, module: str, tests: list[str], timeout: float) -> None:
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    shutil.copytree(ROOT / "lcom", work / "lcom", ignore=ignore)
    shutil.copytree(ROOT / "tests", work / "tests", ignore=ignore)
    for folder in TREE:  # read by tests that check the source tree (the public API's importers, the docs)
        shutil.copytree(ROOT / folder, work / folder, ignore=ignore)
    text = (ROOT / "pyproject.toml").read_text()
    if "[tool.mutmut]" in text:
        raise SystemExit("pyproject.toml has its own [tool.mutmut] table; this script writes one per module")
    # mutmut 3.8 limits each mutant to ceil((t_tests + timeout_constant) * timeout_multiplier * 2) CPU-seconds
    # and to half that in wall time. A multiplier of 0.5 (a wall limit of 0.5 * t_tests + 5 s) stops the
    # survivors of any test set slower than ~10 s before their tests end, and the timeouts count as kills
    # (8 of 10 such timeouts read by hand were survivors or equivalent mutants). With 2, a mutant must run
    # past 2 * (t_tests + timeout) wall seconds to count as a hang.
    text += f"""
[tool.mutmut]
source_paths = ["lcom"]
only_mutate = {_toml_list([f"lcom/{module}.py"])}
pytest_add_cli_args_test_selection = {_toml_list(tests)}
pytest_add_cli_args = ["-p", "no:cacheprovider", "-q"]
timeout_multiplier = 2.0
timeout_constant = {float(timeout)}
use_git_change_detection = false
also_copy = {_toml_list(TREE)}
"""
    (work / "pyproject.toml").write_text(text)


def _env() -> dict:
    env = dict(os.environ)
    for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        env.setdefault(k, "1")
    env.setdefault("MUJOCO_GL", "egl")
    env.setdefault("HF_HUB_OFFLINE", "1")
    env.pop("MUTANT_UNDER_TEST", None)
    return env


def _code_tokens(text: str) -> list[str] | None:
    """The tokens of a line of code with every string literal's contents blanked (None: not tokenizable)."""
    import io
    import tokenize

    try:
        toks = list(tokenize.generate_tokens(io.StringIO(text.strip() + "\n").readline))
    except (tokenize.TokenError, IndentationError, SyntaxError):
        return None
    out = []
    for t in toks:
        if t.type == tokenize.STRING:
            out.append("<str>")
        elif t.type == getattr(tokenize, "FSTRING_MIDDLE", -1):
            out.append("<fstr>")
        elif t.type not in (tokenize.NEWLINE, tokenize.NL, tokenize.ENDMARKER, tokenize.INDENT, tokenize.DEDENT,
                            tokenize.COMMENT):
            out.append(t.string)
    return out


def text_only(old: str, new: str) -> bool:
    """Whether a mutation changes only the text inside string literals (an error message, a label)."""
    a, b = _code_tokens(old), _code_tokens(new)
    return a is not None and a == b and old != new


def source_line(src_lines: list[str], tree: ast.Module, row: dict) -> tuple[int | None, str, str]:
    """(file line, original text, mutated text) of a mutant from mutmut's function-level diff."""
    diff = row.get("diff", "")
    minus = [ln[1:] for ln in diff.splitlines() if ln.startswith("-") and not ln.startswith("---")]
    plus = [ln[1:] for ln in diff.splitlines() if ln.startswith("+") and not ln.startswith("+++")]
    node = None
    scope = tree.body
    if row["class"]:
        scope = next((n.body for n in tree.body if isinstance(n, ast.ClassDef) and n.name == row["class"]), [])
    for n in scope:
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and n.name == row["function"]:
            node = n
    if node is None or not minus:
        return None, " / ".join(s.strip() for s in minus), " / ".join(s.strip() for s in plus)
    start = node.decorator_list[0].lineno if node.decorator_list else node.lineno
    m = re.search(r"^@@ -(\d+)", diff, re.M)
    guess = None
    if m:
        hunk = diff[m.end():].splitlines()[1:]
        k = next(i for i, ln in enumerate(hunk) if ln.startswith("-"))
        offset = int(m.group(1)) + sum(1 for ln in hunk[:k] if not ln.startswith("+"))
        guess = start + offset - 1
    span = range(start, (node.end_lineno or start) + 1)
    hits = [i for i in span if src_lines[i - 1] == minus[0]]
    line = min(hits, key=lambda i: abs(i - (guess or i))) if hits else guess
    return line, " / ".join(s.strip() for s in minus), " / ".join(s.strip() for s in plus)


def run_module(module: str, args) -> dict:
    work = Path(args.workdir).resolve() / module.replace("/", ".")
    tests = args.tests or tests_for(module)
    missing = [t for t in tests if not (ROOT / t).exists()]
    if missing:
        raise SystemExit(f"{module}: no such test file {missing}")
    prepare(work, module, tests, args.timeout)
    rel = f"lcom/{module}.py"
    t0 = time.perf_counter()
    names: list[str] = []
    log = open(work / "mutmut.log", "w")
    try:
        if args.sample:
            gen = subprocess.run([sys.executable, "-c", _GENERATE, rel], cwd=work, env=_env(),
                                 capture_output=True, text=True)
            if gen.returncode:
                raise SystemExit(f"{module}: mutant generation failed\n{gen.stderr[-2000:]}")
            every = json.loads(gen.stdout)
            names = sorted(random.Random(f"{args.seed}:{module}").sample(every, min(args.sample, len(every))))
        cmd = [sys.executable, "-m", "mutmut", "run", "--max-children", "1", *names]
        r = subprocess.run(cmd, cwd=work, env=_env(), stdout=log, stderr=subprocess.STDOUT)
    finally:
        log.close()
    seconds = time.perf_counter() - t0
    # mutmut stops with rc 1 when no mapped test calls any (sampled) mutant: those survive as "no tests"
    no_tests = "could not find any test case" in (work / "mutmut.log").read_text(errors="replace")
    if r.returncode and not no_tests:
        tail = (work / "mutmut.log").read_text(errors="replace")[-3000:]
        raise SystemExit(f"{module}: mutmut run failed (rc {r.returncode}); see {work}/mutmut.log\n{tail}")
    col = subprocess.run([sys.executable, "-c", _COLLECT, rel], cwd=work, env=_env(), capture_output=True,
                         text=True)
    if col.returncode:
        raise SystemExit(f"{module}: reading mutmut's results failed\n{col.stderr[-2000:]}")
    rows = json.loads(col.stdout)
    if no_tests:
        for row in rows:
            if row["status"] == "not checked":
                row["status"] = "no tests"
    population = len(rows)
    if names:
        rows = [r for r in rows if r["name"] in set(names)]
    src = (ROOT / rel).read_text()
    tree, src_lines = ast.parse(src), src.splitlines()
    survivors = []
    counts: dict[str, int] = {}
    text = {"mutants": 0, "killed": 0}
    for row in rows:
        counts[row["status"]] = counts.get(row["status"], 0) + 1
        line, old, new = source_line(src_lines, tree, row)
        is_text = text_only(old, new)
        text["mutants"] += is_text
        text["killed"] += is_text and row["status"] in KILLED
        if row["status"] not in KILLED:
            survivors.append({"where": f"{rel}:{line}", "status": row["status"], "name": row["name"],
                              "from": old, "to": new, "text_only": is_text})
    survivors.sort(key=lambda s: (int(s["where"].rpartition(":")[2]) if s["where"][-1].isdigit() else 0))
    killed = sum(v for k, v in counts.items() if k in KILLED)
    if not args.keep:
        shutil.rmtree(work / "mutants", ignore_errors=True)
    return {"module": module, "tests": tests, "mutants": len(rows), "population": population,
            "killed": killed, "counts": counts, "text_only": text, "seconds": round(seconds, 1), "survivors": survivors}


def _digest(folder: Path) -> str:
    h = hashlib.sha256()
    for p in sorted(folder.rglob("*.py")):
        h.update(str(p.relative_to(folder)).encode() + p.read_bytes())
    return h.hexdigest()


def stratified(results: list[dict]) -> tuple[float, float, int]:
    """(share killed, its SE, mutants): each module's share weighted by its number of mutants."""
    strata = [r for r in results if r["mutants"]]
    pop = sum(r["population"] for r in strata)
    share = sum(r["population"] * estimate(r["killed"], r["mutants"], r["population"])[0] for r in strata) / pop
    se = math.sqrt(sum((r["population"] / pop) ** 2 * estimate(r["killed"], r["mutants"], r["population"])[1] ** 2
                       for r in strata))
    return share, se, pop


def combine(paths: list[str]) -> int:
    """Print each module's latest result across ``paths`` and the stratified estimate over all of them."""
    latest: dict[str, tuple[dict, str]] = {}
    for path in paths:
        for r in json.loads(Path(path).read_text())["modules"]:
            r.setdefault("population", r["mutants"])
            latest[r["module"]] = (r, Path(path).name)
    print(f"{'module':18s} {'killed':>7s} {'tested':>7s} {'mutants':>8s}  score      from")
    for m, (r, src) in sorted(latest.items()):
        p, se = estimate(r["killed"], r["mutants"], r["population"])
        print(f"{m:18s} {r['killed']:7d} {r['mutants']:7d} {r['population']:8d}  {100 * p:5.1f} % ± {100 * se:4.1f}  {src}")
    share, se, pop = stratified([r for r, _ in latest.values()])
    print(f"\nlcom/ ({len(latest)} modules, {pop} mutants): {100 * share:.1f} % ± {100 * se:.1f} killed (stratified)")
    return 0


def estimate(killed: int, n: int, population: int) -> tuple[float, float]:
    p = killed / n if n else float("nan")
    if n >= population or n < 2:
        return p, 0.0
    fpc = (population - n) / (population - 1)
    return p, math.sqrt(p * (1 - p) / n * fpc)


def _code_share(*results) -> float:
    """The share killed among the mutants that change more than the text inside a string literal."""
    n = sum(r["mutants"] - r["text_only"]["mutants"] for r in results)
    k = sum(r["killed"] - r["text_only"]["killed"] for r in results)
    return k / n if n else float("nan")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--modules", nargs="+", default=CORE,
                    help="lcom modules to mutate (paths under lcom/ without .py, e.g. model/belief; 'all' = every "
                         "module); default: the core")
    ap.add_argument("--tests", nargs="+", help="test files for every module instead of the mapping")
    ap.add_argument("--sample", type=int, default=0, help="mutants per module to test (0 = all)")
    ap.add_argument("--seed", type=int, default=0, help="seed of --sample")
    ap.add_argument("--timeout", type=float, default=10.0,
                    help="seconds added to the tests' unmutated time t: a mutant running past 2 (t + timeout) wall seconds is a hang")
    ap.add_argument("--workdir", default=str(ROOT / ".mutation"), help="scratch folder (one subfolder per module)")
    ap.add_argument("--keep", action="store_true", help="keep each module's mutants/ tree (for `mutmut show`)")
    ap.add_argument("--json", help="write the results here")
    ap.add_argument("--combine", nargs="+", metavar="JSON",
                    help="mutate nothing: print the stratified estimate over these runs' --json files "
                         "(a module in a later file replaces the earlier one's)")
    args = ap.parse_args(argv)
    if args.combine:
        return combine(args.combine)
    try:
        import mutmut  # noqa: F401
    except ImportError:
        raise SystemExit('mutmut is not installed: pip install -e ".[dev,mutation]"') from None
    modules = args.modules
    if modules == ["all"]:
        modules = modules_of_the_core()
    before = _digest(ROOT / "lcom")
    t0 = time.perf_counter()
    results = []
    try:
        for module in modules:
            if not (ROOT / "lcom" / f"{module}.py").exists():
                raise SystemExit(f"no module lcom/{module}.py")
            res = run_module(module, args)
            results.append(res)
            if args.json:  # after every module, so a long run can be read (or stopped) half way
                Path(args.json).parent.mkdir(parents=True, exist_ok=True)
                Path(args.json).write_text(json.dumps({"modules": results, "partial": True}, indent=1))
            p, se = estimate(res["killed"], res["mutants"], res["population"])
            print(f"  {module:26s} {res['killed']:4d}/{res['mutants']:<4d} killed  {100 * p:5.1f} %"
                  + (f" ± {100 * se:.1f}" if args.sample else "") + f"   ({res['seconds']:.0f} s)", flush=True)
    finally:
        if _digest(ROOT / "lcom") != before:
            print("WARNING: lcom/ changed during the run (another process, or a bug here): check git diff lcom/",
                  file=sys.stderr)
    wall = time.perf_counter() - t0
    killed = sum(r["killed"] for r in results)
    n = sum(r["mutants"] for r in results)
    print()
    print(f"{'module':26s} {'mutants':>8s} {'killed':>7s} {'survived':>9s} {'no tests':>9s} {'timeout':>8s} "
          f"{'score':>8s} {'code only':>10s}")
    for r in results:
        c = r["counts"]
        p, se = estimate(r["killed"], r["mutants"], r["population"])
        print(f"{r['module']:26s} {r['mutants']:8d} {r['killed']:7d} {c.get('survived', 0):9d} "
              f"{c.get('no tests', 0):9d} {c.get('timeout', 0):8d} {100 * p:7.1f}%"
              + (f" ± {100 * se:.1f}" if args.sample else "") + f" {100 * _code_share(r):9.1f}%")
    if args.sample:
        # stratified: each module's estimate weighted by its number of mutants (modules without any left out)
        share, se, pop = stratified(results)
        print(f"{'all (estimated)':26s} {n:8d} {killed:7d} {'':9s} {'':9s} {'':8s} {100 * share:7.1f}% ± {100 * se:.1f}"
              f"   (of {pop} mutants)")
    else:
        share = killed / n if n else float("nan")
        print(f"{'all':18s} {n:8d} {killed:7d} {'':9s} {'':9s} {'':8s} {100 * share:7.1f}% "
              f"{100 * _code_share(*results):9.1f}%")
    tn = sum(r["text_only"]["mutants"] for r in results)
    print(f"\nmutation score: {100 * share:.1f} % of {n} mutants killed ({wall:.0f} s); "
          f"{100 * _code_share(*results):.1f} % of the {n - tn} that change code, not only a string's text")
    surv = [s for r in results for s in r["survivors"]]
    if surv:
        print(f"\nsurvivors ({len(surv)}):")
        for s in surv:
            tag = "" if s["status"] == "survived" else f" [{s['status']}]"
            tag += " [text]" if s["text_only"] else ""
            print(f"  {s['where']}{tag}: {s['from']}  ->  {s['to']}")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({"modules": results, "score": share, "mutants": n, "killed": killed,
                                               "seconds": round(wall, 1), "sample": args.sample,
                                               "seed": args.seed, "timeout": args.timeout}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
