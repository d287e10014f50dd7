"""Mutation testing of the modules where a silent bug is dangerous: ``make mutants``.

Each target of ``mutation/targets.toml`` is mutated by mutmut (3.x) in a scratch copy of the
working tree, against its mirrored tests only. A mutant counts as detected when a test fails,
times out or crashes on it. The score of a module is detected / (mutants - equivalent), where
the equivalent mutants (no test can tell them from the original) are listed, each with its
reason, in ``mutation/equivalent.toml``.

The scores are recorded in ``mutation/scores.json``; a run fails when a module scores below its
recorded value. ``--record`` writes the new scores (after adding tests, to raise the bar). The
diffs of the mutants that no test caught go to ``out/mutation/<module>.md``.

Why mutmut: it forks a process that has imported the code and the tests once, and runs for
each mutant only the tests that reached the mutated function, so a module's few hundred
mutants take minutes on two cores. cosmic-ray starts a fresh test run for every mutant, which
here costs 3-5 s of imports alone (numpy, scipy, trimesh, PyBullet, torch).

Usage::

    python mutation/run.py [--only TEXT] [--record] [--max-children N] [--keep]
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

try:
    import tomllib
except ImportError:  # Python 3.10: mutmut brings the toml package there
    import toml as tomllib  # type: ignore[no-redef]

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
TARGETS = HERE / "targets.toml"
EQUIVALENT = HERE / "equivalent.toml"
SCORES = HERE / "scores.json"
REPORTS = ROOT / "out" / "mutation"
#: mutmut's statuses that mean a test told the mutant from the original
DETECTED = frozenset({"killed", "timeout", "caught by type check", "segfault"})
#: the packages the tests import from the scratch copy
PACKAGES = (
    "sawyer_grasp_common",
    "analytic_planner",
    "robot_core",
    "meshes",
    "sawyer_grasp_env",
    "agents",
    "hardware",
    "scaleout",
    "vision",
    "sawyer_grasp_cli",
)


@dataclass(frozen=True)
class Target:
    """One module and its tests (a row of targets.toml)."""

    name: str
    source: str
    tests: tuple[str, ...]
    functions: tuple[str, ...] = ()

    @property
    def module(self) -> str:
        """Dotted module name of :attr:`source`."""
        return self.source.removesuffix(".py").replace("/", ".")

    def patterns(self) -> list[str]:
        """mutmut mutant-name globs selecting this target's mutants."""
        if not self.functions:
            return [f"{self.module}.*"]
        return [f"{self.module}.{f}__mutmut_*" for f in self.functions]


@dataclass(frozen=True)
class Result:
    """The outcome of one target's run."""

    target: Target
    status: dict[str, str]  # mutant name -> mutmut status
    equivalent: frozenset[str]
    seconds: float

    @property
    def counted(self) -> list[str]:
        return [m for m in self.status if m not in self.equivalent]

    @property
    def detected(self) -> int:
        return sum(self.status[m] in DETECTED for m in self.counted)

    @property
    def missed(self) -> list[str]:
        return [m for m in self.counted if self.status[m] not in DETECTED]

    @property
    def score(self) -> float:
        return self.detected / len(self.counted) if self.counted else 1.0

    def entry(self) -> dict[str, float | int]:
        """The row of scores.json."""
        return {
            "score": round(self.score, 3),
            "mutants": len(self.status),
            "detected": self.detected,
            "equivalent": len(self.equivalent),
        }


def load_targets() -> list[Target]:
    rows = tomllib.loads(TARGETS.read_text(encoding="utf-8"))["target"]
    return [
        Target(r["name"], r["source"], tuple(r["tests"]), tuple(r.get("functions", ())))
        for r in rows
    ]


def load_equivalent() -> dict[str, str]:
    """Mutant name -> why no test can catch it."""
    if not EQUIVALENT.exists():
        return {}
    rows = tomllib.loads(EQUIVALENT.read_text(encoding="utf-8")).get("equivalent", [])
    return {r["mutant"]: r["why"] for r in rows}


def scratch_copy(dest: Path) -> None:
    """The working tree's tracked and untracked (not ignored) files, copied to ``dest``."""
    listed = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=ROOT,
        check=True,
        capture_output=True,
    ).stdout.decode()
    for rel in filter(None, listed.split("\0")):
        src = ROOT / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)


def configure(dest: Path, target: Target) -> None:
    """Point mutmut at the target: its [tool.mutmut] table in the scratch pyproject.toml."""
    table = {
        "source_paths": [target.source],
        "also_copy": [*PACKAGES, "tests/helpers"],
        "pytest_add_cli_args_test_selection": list(target.tests),
        # the same hypothesis examples every run: a score must not depend on luck
        "pytest_add_cli_args": ["-p", "no:cacheprovider", "-q", "--hypothesis-seed=0"],
    }
    lines = ["", "[tool.mutmut]"] + [f"{k} = {json.dumps(v)}" for k, v in table.items()]
    with (dest / "pyproject.toml").open("a", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")


def run_target(
    target: Target, tree: Path, equivalent: dict[str, str], children: int, keep: bool
) -> Result:
    """Mutate ``target`` in a copy of ``tree`` (the working tree as the run started)."""
    from mutmut.stats import status_by_exit_code

    start = time.monotonic()
    scratch = Path(tempfile.mkdtemp(prefix="sawyer-grasp-mutants-"))
    try:
        shutil.copytree(tree, scratch, dirs_exist_ok=True)
        configure(scratch, target)
        log = scratch / "mutmut.log"
        with log.open("w", encoding="utf-8") as out:
            cmd = [sys.executable, "-m", "mutmut", "run", "--max-children", str(children)]
            done = subprocess.run(
                [*cmd, *target.patterns()], cwd=scratch, stdout=out, stderr=subprocess.STDOUT
            )
        meta = scratch / "mutants" / f"{target.source}.meta"
        if done.returncode != 0 or not meta.exists():
            tail = log.read_text(encoding="utf-8", errors="replace")[-2000:]
            raise SystemExit(f"error: mutmut failed on {target.name}:\n{tail}")
        codes = json.loads(meta.read_text(encoding="utf-8"))["exit_code_by_key"]
        picked = {
            m: status_by_exit_code[c]
            for m, c in codes.items()
            if any(fnmatch.fnmatchcase(m, p) for p in target.patterns())
        }
        result = Result(
            target, picked, frozenset(equivalent) & picked.keys(), time.monotonic() - start
        )
        write_report(result, scratch, equivalent)
        return result
    finally:
        if keep:
            print(f"  scratch copy kept: {scratch}")
        else:
            shutil.rmtree(scratch, ignore_errors=True)


#: run in the scratch copy (mutmut reads its configuration from the working directory)
_DIFFS = """
import json, sys
from mutmut.__main__ import find_mutant, get_diff_for_mutant
names = json.loads(sys.stdin.read())
print(json.dumps({n: get_diff_for_mutant(n, path=find_mutant(n).path) for n in names}))
"""


def write_report(result: Result, scratch: Path, equivalent: dict[str, str]) -> None:
    """The diff of every mutant no test caught, and of the listed equivalent ones."""
    REPORTS.mkdir(parents=True, exist_ok=True)
    path = REPORTS / (result.target.name.split(" ")[0].replace("/", "_") + ".md")
    names = [*result.missed, *sorted(result.equivalent)]
    diffs = json.loads(
        subprocess.run(
            [sys.executable, "-c", _DIFFS],
            cwd=scratch,
            input=json.dumps(names),
            capture_output=True,
            text=True,
            check=True,
        ).stdout
    )
    parts = [f"# {result.target.name}: {result.detected} of {len(result.counted)} detected\n"]
    for name in names:
        label = f"equivalent: {equivalent[name]}" if name in equivalent else result.status[name]
        parts.append(f"## {name} ({label})\n\n```diff\n{diffs[name].strip()}\n```\n")
    path.write_text("\n".join(parts), encoding="utf-8")
    path.with_suffix(".json").write_text(json.dumps(result.entry()) + "\n", encoding="utf-8")


def table(results: list[Result], recorded: dict[str, dict[str, float]]) -> str:
    head = f"{'module':<32} {'mutants':>7} {'detected':>8} {'missed':>6} {'equiv':>5} "
    head += f"{'score':>6} {'recorded':>8} {'min':>5}"
    lines = [head, "-" * len(head)]
    for r in results:
        before = recorded.get(r.target.name, {}).get("score")
        shown = "-" if before is None else f"{before:.3f}"
        lines.append(
            f"{r.target.name:<32} {len(r.status):>7} {r.detected:>8} {len(r.missed):>6} "
            f"{len(r.equivalent):>5} {r.score:>6.3f} {shown:>8} {r.seconds / 60:>5.1f}"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", help="run only the targets whose name contains this text")
    parser.add_argument("--record", action="store_true", help="write the scores as the new bar")
    parser.add_argument("--max-children", type=int, default=2, help="mutmut workers (2)")
    parser.add_argument("--keep", action="store_true", help="keep the scratch copies")
    args = parser.parse_args(argv)
    try:
        import mutmut  # noqa: F401
    except ImportError:
        print("error: make mutants needs mutmut: pip install 'mutmut==3.10.0'", file=sys.stderr)
        return 2
    targets = [t for t in load_targets() if args.only is None or args.only in t.name]
    if not targets:
        print(f"error: no target's name contains {args.only!r}", file=sys.stderr)
        return 2
    equivalent = load_equivalent()
    recorded = json.loads(SCORES.read_text(encoding="utf-8")) if SCORES.exists() else {}
    results = []
    with tempfile.TemporaryDirectory(prefix="sawyer-grasp-tree-") as tree:
        scratch_copy(Path(tree))  # once: edits made while it runs do not reach later targets
        for k, target in enumerate(targets, 1):
            print(f"[{k}/{len(targets)}] {target.name}: mutating {target.source}", flush=True)
            results.append(run_target(target, Path(tree), equivalent, args.max_children, args.keep))
            r = results[-1]
            print(
                f"  {r.detected} of {len(r.counted)} detected ({r.score:.1%}), "
                f"{r.seconds / 60:.1f} min",
                flush=True,
            )
    print(table(results, recorded))
    print(f"diffs of the mutants no test caught: {REPORTS}/")
    if args.record:
        for r in results:
            recorded[r.target.name] = r.entry()
        SCORES.write_text(json.dumps(recorded, indent=2, sort_keys=True) + "\n", encoding="utf-8")
        print(f"recorded in {SCORES.relative_to(ROOT)}")
        return 0
    dropped = [
        r.target.name
        for r in results
        if r.target.name in recorded and r.score < recorded[r.target.name]["score"] - 5e-4
    ]
    new = [r.target.name for r in results if r.target.name not in recorded]
    if new:
        print(f"note: no recorded score for {', '.join(new)} (run with --record)")
    if dropped:
        print(f"error: the score dropped below the recorded one: {', '.join(dropped)}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
