"""Criterion benches of two revisions side by side: the old one and the working tree, interleaved.

    python benches/criterion_ab.py OLD_REV [--rounds 2] [--benches kinematics simulation] [--old-tree DIR]

Checks ``OLD_REV`` out into a git worktree beside this one (``target/criterion-ab/old``; or uses
``--old-tree``, an existing checkout of it whose build is warm), builds both
trees' criterion benches of ``parapose-core`` in release, then runs them in turns (old, new, old,
new, ...) so that a change in the machine's load hits both alike, each result saved as a criterion
baseline. It prints per benchmark the median of each run and the ratio new/old of the fastest runs
(the least disturbed); a ratio within the runs' own spread is noise. Nothing is asserted: a timed
figure is a measurement, not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WORK = ROOT / "target" / "criterion-ab"


def bench_executables(tree: Path, benches: list[str]) -> dict[str, Path]:
    """Build ``benches`` of parapose-core in ``tree`` and return their executables (cargo's JSON)."""
    command = ["cargo", "bench", "-p", "parapose-core", "--no-run", "--message-format=json"]
    for bench in benches:
        command += ["--bench", bench]
    out = checked(command, tree)
    found = {}
    for line in out.splitlines():
        message = json.loads(line)
        target = message.get("target", {})
        if (
            message.get("reason") == "compiler-artifact"
            and message.get("executable")
            and target.get("name") in benches
            and "bench" in target.get("kind", [])
        ):
            found[target["name"]] = Path(message["executable"])
    return found


def checked(command: list[str], cwd: Path, env: dict[str, str] | None = None) -> str:
    """``command``'s standard output; when it fails, exit naming it with the end of its errors."""
    done = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        tail = "\n".join(done.stderr.splitlines()[-20:])
        sys.exit(f"{' '.join(command[:3])} in {cwd} failed (exit {done.returncode}):\n{tail}")
    return done.stdout


def revision(tree: Path, name: str) -> str | None:
    """The commit ``name`` is in the repository at ``tree``, or None when it names none."""
    found = subprocess.run(
        ["git", "rev-parse", "--verify", "--quiet", f"{name}^{{commit}}"],
        cwd=tree,
        capture_output=True,
        text=True,
    )
    return found.stdout.strip() if found.returncode == 0 else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", help="the revision to compare against (a commit, tag or branch)")
    parser.add_argument("--rounds", type=int, default=2, help="runs of each tree, interleaved, >= 1 (2)")
    parser.add_argument("--benches", nargs="+", default=["kinematics", "simulation"])
    parser.add_argument("--measurement-time", type=float, default=4.0, help="criterion's, s, > 0 (4)")
    parser.add_argument("--old-tree", type=Path, help="an existing checkout of OLD_REV to build and run")
    args = parser.parse_args()
    if args.rounds < 1:
        parser.error(f"--rounds {args.rounds}: give at least 1")
    if not args.measurement_time > 0 or args.measurement_time == float("inf"):
        parser.error(f"--measurement-time {args.measurement_time}: give a finite number of seconds > 0")
    wanted = revision(ROOT, args.old)
    if wanted is None:
        parser.error(f"{args.old}: not a revision of this repository (give a commit, tag or branch)")

    old_tree = args.old_tree or WORK / "old"
    if args.old_tree is None:
        if old_tree.exists():
            subprocess.run(["git", "worktree", "remove", "--force", str(old_tree)], cwd=ROOT, check=True)
        subprocess.run(["git", "worktree", "add", "--detach", str(old_tree), wanted], cwd=ROOT, check=True)
    elif not old_tree.is_dir() or revision(old_tree, "HEAD") != wanted:
        parser.error(f"--old-tree {old_tree}: not a checkout of {args.old} (or leave it out)")
    trees = {"old": old_tree, "new": ROOT}
    executables = {name: bench_executables(tree, args.benches) for name, tree in trees.items()}
    for name, found in executables.items():
        missing = sorted(set(args.benches) - set(found))
        if missing:
            parser.error(f"the {name} tree has no criterion bench {', '.join(missing)} in parapose-core")
    home = WORK / "criterion"
    shutil.rmtree(home, ignore_errors=True)
    env = {**os.environ, "CRITERION_HOME": str(home)}
    for round_index in range(1, args.rounds + 1):
        for name, tree in trees.items():
            for bench, executable in executables[name].items():
                print(f"round {round_index}: {name} {bench} ...", flush=True)
                checked(
                    [
                        str(executable),
                        "--bench",
                        "--noplot",
                        "--warm-up-time",
                        "1",
                        "--measurement-time",
                        str(args.measurement_time),
                        "--save-baseline",
                        f"{name}-{round_index}",
                    ],
                    tree / "crates" / "parapose-core",
                    env,
                )
    print_table(home, args.rounds)
    if args.old_tree is None:
        subprocess.run(["git", "worktree", "remove", "--force", str(old_tree)], cwd=ROOT, check=True)


def print_table(home: Path, rounds: int) -> None:
    """Per benchmark: the median of every run, ns, and new/old of the fastest runs."""
    medians: dict[str, dict[str, float]] = {}
    for estimates in home.rglob("estimates.json"):
        baseline = estimates.parent.name
        if baseline in ("new", "base", "change"):
            continue
        bench = estimates.parent.parent.relative_to(home).as_posix()
        medians.setdefault(bench, {})[baseline] = json.loads(estimates.read_text())["median"][
            "point_estimate"
        ]
    runs = [f"{name}-{i}" for name in ("old", "new") for i in range(1, rounds + 1)]
    print(f"{'benchmark':36s}" + "".join(f"{run:>12s}" for run in runs) + "   new/old (fastest runs)")
    for bench, values in sorted(medians.items()):
        if not all(run in values for run in runs):
            continue
        old = min(values[f"old-{i}"] for i in range(1, rounds + 1))
        new = min(values[f"new-{i}"] for i in range(1, rounds + 1))
        cells = "".join(f"{values[run]:12.4g}" for run in runs)
        print(f"{bench:36s}{cells}   {new / old:.3f}")


if __name__ == "__main__":
    main()
