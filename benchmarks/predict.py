"""The as-built prediction's cost (issue 23), as ratios measured in one run.

    python benchmarks/predict.py [--rounds N]

Interleaved round by round, N fresh processes each (median), simulation cache off
(``MOLDGEN_CACHE_DIR=off``: every prediction runs its FE):

* ``moldgen predict --template swimmer`` (the as-built headline: the section FE to 4 mL and on to
  the working pressure or the envelope's end, and the plate block from the same run) against
  ``python -c "import numpy, scipy.sparse, skfem"`` (the imports no FE can avoid);
  target <= 2.5x;
* ``moldgen simulate --template swimmer --volume 4 --mesh-size 1.5`` against the same imports
  (the 0.1.x reference point: the 4 mL point alone);
* ``moldgen predict --strain-limiter none --model composite --by plate`` (the paper's plate
  path: no FE) against ``moldgen --help`` and against the same imports;
* in process, after one warm-up call: ``moldgen.predict(spec)`` for the three templates, cache
  off (median of N calls each); target <= 0.4 s.

It prints figures and PASS/MISS lines; it never fails on a time.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))
from _common import machine, table  # noqa: E402

CMDS = {
    "imports": [sys.executable, "-c", "import numpy, scipy.sparse, skfem"],
    "help": [sys.executable, "-m", "moldgen.cli", "--help"],
    "predict swimmer": [sys.executable, "-m", "moldgen.cli", "predict", "--template", "swimmer"],
    "simulate 4 mL": [sys.executable, "-m", "moldgen.cli", "simulate", "--template", "swimmer",
                      "--volume", "4", "--mesh-size", "1.5"],
    "predict plate (none)": [sys.executable, "-m", "moldgen.cli", "predict", "--strain-limiter",
                             "none", "--model", "composite", "--by", "plate"],
}


def _wall(cmd: list[str], env: dict) -> float:
    t = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    env = {**os.environ, "MOLDGEN_CACHE_DIR": "off"}
    for cmd in CMDS.values():           # warm the bytecode caches, unmeasured
        _wall(cmd, env)
    times: dict[str, list[float]] = {k: [] for k in CMDS}
    for _ in range(args.rounds):
        for k, cmd in CMDS.items():
            times[k].append(_wall(cmd, env))
    med = {k: statistics.median(v) for k, v in times.items()}
    print(machine())
    print(f"\nWhole processes, median of {args.rounds} (cache off):\n")
    print(table(["command", "median s", "x imports", "x --help"],
                [[k, f"{med[k]:.3f}", f"{med[k] / med['imports']:.2f}",
                  f"{med[k] / med['help']:.2f}"] for k in CMDS]))
    r = med["predict swimmer"] / med["imports"]
    print(f"\n{'PASS' if r <= 2.5 else 'MISS'}: predict swimmer (as built) {r:.2f}x the imports "
          "(target <= 2.5x)")

    os.environ["MOLDGEN_CACHE_DIR"] = "off"
    import moldgen

    rows = []
    worst = 0.0
    for name in moldgen.TEMPLATES:
        spec = moldgen.load_template(name)
        moldgen.predict(spec)            # warm-up: imports, material, first assembly
        ts = []
        for _ in range(args.rounds):
            t = time.perf_counter()
            d = moldgen.predict(spec)
            ts.append(time.perf_counter() - t)
        m = statistics.median(ts)
        worst = max(worst, m)
        rows.append([name, f"{m:.3f}", f"{d.phi_deg:.3f}", f"{d.working.pressure_kpa:.3g}"])
    print(f"\nIn process, moldgen.predict(spec) after warm-up, median of {args.rounds} (cache "
          "off):\n")
    print(table(["template", "s", "phi at 4 mL (deg)", "working point (kPa)"], rows))
    print(f"\n{'PASS' if worst <= 0.4 else 'MISS'}: in-process predict {worst:.3f} s at the "
          "slowest template (target <= 0.4 s)")


if __name__ == "__main__":
    main()
