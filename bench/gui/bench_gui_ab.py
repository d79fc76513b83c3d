"""The GUI benchmark of an earlier commit and of this checkout (or of a second commit), one right after the other on
the same machine: ``python -m bench.gui.bench_gui_ab --base COMMIT (--model DIR | --head COMMIT) [--runs N]
[--name gui_ab]``.

Timings of the app drift with the machine (one 3D render of the 10k-face body took 24 ms on Dec 13 and 38 ms with
the same code on Dec 17), so a table of today's app cannot be compared with an old table. This runs both now:

- the earlier commit runs its own benchmark in a temporary git worktree (``bench/bench_gui.py`` before the bench
  package existed, ``python -m bench.gui.bench_gui`` after), with its own bundled model: ``--model`` should be that
  model (e.g. ``bench/models/bundled-2026-12-13`` for commits of Dec 13) so that only the code differs;
- this checkout runs ``python -m bench.gui.bench_gui --model DIR``; or, with ``--head``, that commit runs its own
  benchmark in a second worktree, with its own bundled model (e.g. the commits just before and after a change that
  should leave the app's behaviour as it was).

Both tables are read back and put side by side: the measures, the stage times and the render times (medians).
Writes bench/results/NAME.md (and .json); the two runs' own tables stay in the temporary folder, which is removed.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from bench.common import ROOT, git_commit, machine_note, md_table, write_table

ROW = re.compile(r"^\| (?P<measure>[^|]+?) \| (?P<median>[\d.]+|-) \| (?P<target>[^|]*?) \|")
STAGES = re.compile(r"Stage times inside those \(medians, ms\): (?P<list>.*?)\.(?: |$)", re.M)
STAGE = re.compile(r"\s*((?:[^,(]|\([^)]*\))+?) (\d+(?:\.\d+)?)(?:,|$)")
RENDERS = re.compile(r"one render of the 3D view (?P<r3d>[\d.]+) ms, of the UV view (?P<ruv>[\d.]+) ms")


def figures(markdown: str) -> dict[str, float]:
    """``{measure: median ms}`` of a bench_gui table: its rows, its stage times and its render times."""
    out: dict[str, float] = {}
    for line in markdown.splitlines():
        m = ROW.match(line)
        if m and m["median"] != "-" and m["measure"] != "measure":
            out[m["measure"]] = float(m["median"])
    stages = STAGES.search(markdown)
    if stages:
        for name, value in STAGE.findall(stages["list"]):
            out[f"stage: {name}"] = float(value)
    renders = RENDERS.search(markdown)
    if renders:
        out["one render of the 3D view"] = float(renders["r3d"])
        out["one render of the UV view"] = float(renders["ruv"])
    return out


def run_base(base: str, runs: int, work: Path, folder: str = "base") -> tuple[str, str]:
    """Run ``base``'s own GUI benchmark in a worktree; returns ``(its short hash, its table)``."""
    tree = work / folder
    subprocess.run(["git", "worktree", "add", "--detach", "-f", str(tree), base], cwd=ROOT, check=True,
                   capture_output=True)
    try:
        short = subprocess.run(["git", "rev-parse", "--short", base], cwd=ROOT, capture_output=True, text=True,
                               check=True).stdout.strip()
        env = {**_fresh_env(), "PYTHONPATH": str(tree)}
        if (tree / "bench" / "gui" / "bench_gui.py").is_file():
            cmd = [sys.executable, "-m", "bench.gui.bench_gui", "--runs", str(runs)]
        else:
            cmd = [sys.executable, "bench/bench_gui.py", "--runs", str(runs)]
        subprocess.run(cmd, cwd=tree, env=env, check=True)
        return short, (tree / "bench" / "results" / "gui.md").read_text()
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=ROOT, capture_output=True)


def run_here(model: str, runs: int, work: Path) -> str:
    name = "gui_ab_here"
    subprocess.run([sys.executable, "-m", "bench.gui.bench_gui", "--model", model, "--runs", str(runs),
                    "--name", name], cwd=ROOT, env=_fresh_env(), check=True)
    results = ROOT / "bench" / "results"
    text = (results / f"{name}.md").read_text()
    for suffix in (".md", ".json"):  # this run's own table is only an input here
        if (results / f"{name}{suffix}").exists():
            shutil.move(str(results / f"{name}{suffix}"), str(work / f"{name}{suffix}"))
    return text


def _fresh_env() -> dict:
    """This environment, without the mark of a benchmark already re-run under xvfb-run (each run finds its own
    display)."""
    return {k: v for k, v in os.environ.items() if k != "GRAPHSEAM_BENCH_CHILD"}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", required=True, help="the earlier commit (any git revision)")
    parser.add_argument("--model", help="the model folder the base commit bundled (this checkout runs with it)")
    parser.add_argument("--head", help="a second commit to run in a worktree instead of this checkout")
    parser.add_argument("--runs", type=int, default=5, help="runs of each measure (default 5)")
    parser.add_argument("--name", default="gui_ab", help="results table name (default gui_ab)")
    args = parser.parse_args(argv)
    if (args.model is None) == (args.head is None):
        parser.error("give --model (this checkout) or --head (a second commit)")
    with tempfile.TemporaryDirectory(prefix="bench_gui_ab_") as tmp:
        work = Path(tmp)
        short, base_table = run_base(args.base, args.runs, work)
        if args.head:
            head, here_table = run_base(args.head, args.runs, work, folder="head")
        else:
            head, here_table = f"this checkout ({git_commit()})", run_here(args.model, args.runs, work)
    base, here = figures(base_table), figures(here_table)
    rows = []
    for measure in list(base) + [m for m in here if m not in base]:
        a, b = base.get(measure), here.get(measure)
        ratio = f"{b / a:.2f}" if a and b is not None else "-"
        rows.append([measure, "-" if a is None else f"{a:g}", "-" if b is None else f"{b:g}", ratio])
    text = "\n".join([
        f"# The GUI benchmark of {short} and of {head}, side by side", "",
        f"Run one right after the other on the same machine: {short}'s own `bench_gui` with its bundled model, then "
        + (f"{head}'s, with its own" if args.head else f"{head} with `--model {args.model}`")
        + f"; medians of {args.runs} runs each, in ms (ratio: {head} over {short}).", "",
        md_table(["measure", f"{short} (ms)", f"{head} (ms)", "ratio"], rows), "",
        f"Machine: {machine_note()}", ""])
    write_table(args.name, text, {"base": {"commit": short, "figures": base}, "head": {"commit": head, "figures": here},
                                  "model": args.model})
    return 0


if __name__ == "__main__":
    sys.exit(main())
