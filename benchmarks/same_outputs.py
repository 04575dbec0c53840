"""Same outputs before and after a change that must not change behaviour (issue 25's check).

    python benchmarks/same_outputs.py --ref COMMIT [--keep DIR]

Builds the three templates and the README's first design (``--theta -1.5 --rin 0.5``) with the
checkout's code and with ``COMMIT``'s (a temporary ``git worktree``), each in its own process,
cache off (``MOLDGEN_CACHE_DIR=off``), and compares what they wrote: every part file and every
other file byte for byte, report.json as JSON without its timings (``*_s`` keys, ``timings``). Prints one line per
design and file that differs, and a summary; exits 1 if anything differs.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

DESIGNS = {
    "swimmer": ["--template", "swimmer"],
    "adhesion": ["--template", "adhesion"],
    "gripper": ["--template", "gripper"],
    "readme": ["--theta", "-1.5", "--rin", "0.5"],
}


def build_all(code: Path, out: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(code), "MOLDGEN_CACHE_DIR": "off"}
    for name, args in DESIGNS.items():
        cmd = [sys.executable, "-m", "moldgen.cli", "build", *args, "--name", name,
               "--out", str(out / name), "--force"]
        res = subprocess.run(cmd, cwd=code, env=env, capture_output=True, text=True)
        if res.returncode != 0:
            sys.exit(f"build {name} failed in {code}:\n{res.stdout}\n{res.stderr}")


def _untimed(x):
    """report.json without what a clock decides."""
    if isinstance(x, dict):
        return {k: _untimed(v) for k, v in x.items()
                if not (k.endswith("_s") or k in ("timings", "seconds", "elapsed"))}
    if isinstance(x, list):
        return [_untimed(v) for v in x]
    return x


def compare(a: Path, b: Path) -> list[str]:
    diffs = []
    for name in DESIGNS:
        fa = {p.relative_to(a / name): p for p in (a / name).rglob("*") if p.is_file()}
        fb = {p.relative_to(b / name): p for p in (b / name).rglob("*") if p.is_file()}
        for rel in sorted(set(fa) ^ set(fb)):
            diffs.append(f"{name}: {rel} only in {'ref' if rel in fa else 'new'}")
        for rel in sorted(set(fa) & set(fb)):
            if rel.name == "report.json":
                ja, jb = (json.loads(fa[rel].read_text()), json.loads(fb[rel].read_text()))
                if _untimed(ja) != _untimed(jb):
                    keys = sorted(k for k in set(ja) | set(jb)
                                  if _untimed(ja.get(k)) != _untimed(jb.get(k)))
                    diffs.append(f"{name}: report.json differs in {keys}")
            elif fa[rel].read_bytes() != fb[rel].read_bytes():
                diffs.append(f"{name}: {rel} differs")
    return diffs


def digest(folder: Path) -> dict[str, int]:
    n = {"files": 0, "bytes": 0}
    for p in folder.rglob("*"):
        if p.is_file():
            n["files"] += 1
            n["bytes"] += p.stat().st_size
    return n


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ref", required=True, help="the commit to compare with")
    ap.add_argument("--keep", default=None, help="keep both output folders under DIR")
    args = ap.parse_args(argv)
    tmp = Path(args.keep or tempfile.mkdtemp(prefix="same-outputs-"))
    ref_tree = tmp / "ref-tree"
    subprocess.run(["git", "worktree", "add", "--detach", str(ref_tree), args.ref], cwd=ROOT,
                   check=True, capture_output=True)
    try:
        build_all(ref_tree, tmp / "ref")
        build_all(ROOT, tmp / "new")
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(ref_tree)], cwd=ROOT,
                       capture_output=True)
    diffs = compare(tmp / "ref", tmp / "new")
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                          text=True).stdout.strip()
    d = digest(tmp / "new")
    for line in diffs:
        print("DIFF", line)
    print(f"{len(DESIGNS)} designs, {d['files']} files ({d['bytes']} bytes): {args.ref} against "
          f"{head} (+ working tree): {'identical' if not diffs else f'{len(diffs)} differences'}"
          " (report.json compared without timings; every other file byte for byte)")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
