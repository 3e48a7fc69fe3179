"""Speed of this tree against another revision, measured in one run, interleaved.

    python bench/revisions.py [--base REV] [--rounds 3] [--cases ...] [--no-write]

Checks REV out into a temporary git worktree and runs ``bench/revision_probe.py`` for each
case in both trees in turn (old, new, old, new, ...), each in a fresh process with its own
kernel cache, after one warm-up run that compiles. Reports the median figure of each tree
and new/old. The 5% criterion of a refactoring is read off this table.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.common import machine, markdown_table, publish  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CASES = {"cloth64": "M springs/s", "cloth128": "M springs/s", "cloth256": "M springs/s",
         "strand": "substeps/s", "icloth_implicit_euler": "frames/s", "icloth_selle": "frames/s",
         "ihair_implicit_euler": "frames/s", "ihair_selle": "frames/s", "icloth_linear": "frames/s",
         "ihair_linear": "frames/s", "iproblem_linear": "frames/s"}


def _probe(tree: Path, probe: Path, case: str, repeats: int) -> list:
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run([sys.executable, str(probe), case, str(repeats)], cwd=tree, env=env, capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])["values"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--base", default="f509f2c", help="the revision to compare against")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--cases", nargs="+", default=list(CASES))
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args(argv)
    probe = ROOT / "bench" / "revision_probe.py"
    with tempfile.TemporaryDirectory(prefix="hairsim-base-") as tmp:
        base = Path(tmp) / "tree"
        subprocess.run(["git", "worktree", "add", "--detach", str(base), args.base], cwd=ROOT, check=True,
                       capture_output=True)
        try:
            trees = {"old": base, "new": ROOT}
            results = {case: {"old": [], "new": []} for case in args.cases}
            for case in args.cases:
                for tree in trees.values():
                    _probe(tree, probe, case, 1)  # compile and cache
                for _ in range(args.rounds):
                    for label, tree in trees.items():
                        results[case][label] += _probe(tree, probe, case, 1)
                med = {k: statistics.median(v) for k, v in results[case].items()}
                print(f"{case}: old {med['old']:.4g}, new {med['new']:.4g} {CASES[case]}: "
                      f"new/old {med['new'] / med['old']:.3f}", flush=True)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(base)], cwd=ROOT, capture_output=True)
    rows = []
    for case, r in results.items():
        old, new = statistics.median(r["old"]), statistics.median(r["new"])
        rows.append([case, CASES[case], f"{old:,.4g}", f"{new:,.4g}", f"{new / old:.3f}"])
    text = (f"Machine: {machine()}. Command: `python bench/revisions.py --base {args.base}`. Each figure is the "
            f"median of {args.rounds} runs, old and new interleaved, each in a fresh process after a warm-up run; "
            "higher is better.\n\n"
            + markdown_table(["case", "unit", f"{args.base}", "this tree", "this / base"], rows))
    print(text)
    if not args.no_write:
        publish("revisions", f"## This tree against {args.base}\n\n{text}")


if __name__ == "__main__":
    main()
