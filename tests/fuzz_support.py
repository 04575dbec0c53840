"""The one oracle of the hostile-input suites (tests/test_fuzz_*.py) and their tally.

Every case -- a command line, a Python API call, an HTTP request -- must end one of two ways:
success, or a non-zero exit with at most :data:`MAX_LINES` lines and no traceback. It must
finish within a time limit and a memory limit, write no file outside its output folder and no
partial file in it. :func:`run_cli` runs one case in process (click's runner) and checks all
of that; :func:`check_outcome` is the same check for any (exit, text, exception) triple.

Strategies come from :class:`moldgen.spec.designspec.DesignSpec` field metadata (``range``, ``choices``,
``pattern``), the source the CLI options and the web schema come from, so a new field is fuzzed
without anyone adding it here.

With ``MOLDGEN_FUZZ_TALLY=FILE`` set, every case appends one JSON line (family, outcome and
every violation seen) to FILE; docs/make_reliability.py counts them for docs/reliability.md.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import re
import resource
import sys
import time
from pathlib import Path
from typing import Any, Iterable

from click.testing import CliRunner
from hypothesis import strategies as st

from moldgen.spec.designspec import NAME_RE, DesignSpec, Range

MAX_LINES = 3
#: A refusal's line names the value abbreviated: a huge input is not echoed whole.
MAX_LINE_CHARS = 1000
#: Per case, in process; a build of one part takes well under a second.
TIME_LIMIT_S = float(os.environ.get("MOLDGEN_FUZZ_TIME_LIMIT", "30"))
#: Cases that ask for the FE tiers inside predict (``--model large|fe``, ``--profile
#: simulated``, drawn by the slow profile only): a continuation at strain x (R/H)^2 >> 1 may
#: take minutes (measured: 84 s for --model large --R 1000 --strain 1), bounded by its minimum
#: step; they get this limit, and their times are in the tally.
EXPENSIVE_TIME_LIMIT_S = float(os.environ.get("MOLDGEN_FUZZ_EXPENSIVE_LIMIT", "600"))
#: Peak resident set of the test process (ru_maxrss): a case that inflates a bomb trips it.
MEMORY_LIMIT_MB = float(os.environ.get("MOLDGEN_FUZZ_MEMORY_MB", "3000"))

FIELDS = tuple(dataclasses.fields(DesignSpec))
NUMERIC = tuple(f for f in FIELDS if f.metadata.get("range") is not None)
TEXT = tuple(f for f in FIELDS if f.metadata.get("range") is None)
#: Values that are valid but cost seconds per case (the FE tiers inside predict): only the slow
#: profile draws them.
EXPENSIVE = {"model": ("large", "fe"), "profile": ("simulated",)}
#: Every predict runs the as-built section FE, whose cost grows with the section's area R (h_s +
#: h_f) on its 1.5 mm mesh: measured 42 s (1.9 GB traced) for R = 1000 mm and 22 s for h_s =
#: 100 mm, against ~1 s for the templates (~400 mm^2). A case over this area gets the
#: expensive limit.
LARGE_SECTION_MM2 = 3000.0


def is_expensive(changes: dict) -> bool:
    """A case whose own cost is minutes, not a hang: the FE tiers inside predict, or a section
    far larger than the templates' (its as-built FE; see LARGE_SECTION_MM2)."""
    if any(changes.get(k) in v for k, v in EXPENSIVE.items()):
        return True
    base = DesignSpec()
    try:
        area = float(changes.get("R", base.R)) * (float(changes.get("h_s", base.h_s))
                                                   + float(changes.get("h_f", base.h_f)))
    except (TypeError, ValueError, OverflowError):
        return False
    return math.isfinite(area) and area > LARGE_SECTION_MM2
SLOW = os.environ.get("HYPOTHESIS_PROFILE") == "slow"


# --- the tally ---------------------------------------------------------------------------------
def tally(family: str, outcome: str, violations: Iterable[str] = (), **extra: Any) -> None:
    path = os.environ.get("MOLDGEN_FUZZ_TALLY")
    if not path:
        return
    rec = {"family": family, "outcome": outcome, "violations": sorted(set(violations)), **extra}
    with open(path, "a", encoding="utf-8") as fh:
        fh.write(json.dumps(rec) + "\n")


# --- the oracle --------------------------------------------------------------------------------
def lines_of(text: str) -> list[str]:
    return [ln for ln in text.splitlines() if ln.strip()]


def violations_of(exit_code: int, text: str, exception: BaseException | None,
                  elapsed_s: float, *, max_lines: int = MAX_LINES,
                  time_limit_s: float | None = None, report_marker: str | None = None
                  ) -> list[str]:
    """What is wrong with one case's ending (empty: it ended one of the two allowed ways).
    ``report_marker``: a command whose verdict is a report (``check``: exit 1 and ``FAIL:``)
    may print more than 3 lines when it found defects -- that is its answer, not an error."""
    bad = []
    if exception is not None and not isinstance(exception, SystemExit):
        bad.append("traceback")
    if "Traceback (most recent call last)" in text:
        bad.append("traceback")
    report = report_marker is not None and exit_code == 1 and report_marker in text
    if exit_code != 0 and len(lines_of(text)) > max_lines and not report:
        bad.append("lines")
    if exit_code != 0 and any(len(ln) > MAX_LINE_CHARS for ln in lines_of(text)):
        bad.append("long line")
    if elapsed_s > (TIME_LIMIT_S if time_limit_s is None else time_limit_s):
        bad.append("hang")
    if peak_rss_mb() > MEMORY_LIMIT_MB:
        bad.append("memory")
    return bad


def peak_rss_mb() -> float:
    kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return kb / 1024.0 if sys.platform != "darwin" else kb / 1024.0 / 1024.0


def snapshot(root: Path) -> dict[str, int]:
    return {str(p.relative_to(root)): p.stat().st_size
            for p in root.rglob("*") if p.is_file()}


def escapes(before: dict[str, int], after: dict[str, int], allowed: Iterable[str]) -> list[str]:
    """Files new or changed under the sandbox that are not under one of the ``allowed``
    folders (relative to the sandbox)."""
    allowed = [a.rstrip("/") + "/" for a in allowed]
    return [p for p, size in after.items() if before.get(p) != size
            and not any(p.startswith(a) for a in allowed)]


def partial_files(out: Path) -> list[str]:
    """Files under ``out`` that are not complete. Each folder holding a ``report.json`` is a
    build: a file there that its manifest does not list, or whose sha256 differs, or a listed
    file that is missing, is partial; so is any file in no build's folder (a staging temp file,
    a file written before the report, which a build writes last)."""
    if not out.is_dir():
        return []
    from moldgen.files.export import sha256_file

    files = sorted(p for p in out.rglob("*") if p.is_file())
    bad, covered = [], set()
    for report in (p for p in files if p.name == "report.json"):
        d = report.parent
        try:
            manifest = json.loads(report.read_text())["files"]
        except (ValueError, KeyError, TypeError):
            bad.append(str(report))
            continue
        covered.add(report)
        for rel, digest in manifest.items():
            p = d / rel
            covered.add(p)
            if not p.is_file() or sha256_file(p) != digest:
                bad.append(str(p))
    bad += [str(p) for p in files if p not in covered]
    return bad


@dataclasses.dataclass
class Outcome:
    exit_code: int
    output: str
    exception: BaseException | None
    elapsed_s: float
    violations: list[str]
    numeric_warnings: int = 0

    @property
    def ok(self) -> bool:
        return self.exit_code == 0

    @property
    def error_line(self) -> str:
        errs = [ln for ln in lines_of(self.output) if ln.startswith("Error")]
        return errs[-1] if errs else (lines_of(self.output) or [""])[-1]


@contextlib.contextmanager
def numeric_warnings():
    """Record (not raise) RuntimeWarnings, as a user's run prints them: an overflow in the model
    at a 1e-300 mm layer is a printed warning for the user, not a traceback. The list is
    tallied (``numeric_warnings``) so docs/reliability.md says how often it happens."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        seen: list = []
        yield seen
        seen += [w for w in caught if issubclass(w.category, RuntimeWarning)]


@contextlib.contextmanager
def chdir(path: Path):
    old = os.getcwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(old)


def run_cli(family: str, args: list[str], sandbox: Path, *, outs: Iterable[str] = ("work/out",),
            build_outs: Iterable[str] = (), input: bytes | None = None,
            time_limit_s: float | None = None, report_marker: str | None = None) -> Outcome:
    """``moldgen ARGS`` in process, cwd ``sandbox/work`` (created), checked by the oracle:
    ``outs``: folders (relative to ``sandbox``) the case may write in; ``build_outs``: those
    holding a build, whose files must be complete. Tallies and returns the outcome; the caller
    asserts ``not outcome.violations``."""
    from moldgen.cli import main

    work = sandbox / "work"
    work.mkdir(parents=True, exist_ok=True)
    before = snapshot(sandbox)
    t0 = time.perf_counter()
    with chdir(work), numeric_warnings() as seen:
        res = CliRunner().invoke(main, args, input=input, catch_exceptions=True)
    elapsed = time.perf_counter() - t0
    text = res.output
    exc = res.exception
    if exc is not None and not isinstance(exc, SystemExit):
        import traceback

        text += "".join(traceback.format_exception(exc))
    bad = violations_of(res.exit_code, text, exc, elapsed, time_limit_s=time_limit_s,
                        report_marker=report_marker)
    after = snapshot(sandbox)
    if escapes(before, after, outs):
        bad.append("escape")
    for o in build_outs:
        if partial_files(sandbox / o):
            bad.append("partial")
    tally(family, "ok" if res.exit_code == 0 else "error", bad, elapsed_s=round(elapsed, 4),
          numeric_warnings=len(seen), args=shown_args(args))
    return Outcome(res.exit_code, text, exc, elapsed, bad, len(seen))


def shown_args(args: list[str], limit: int = 200) -> str:
    text = " ".join(args)
    return text if len(text) <= limit else text[:limit] + "..."


def assert_clean(o: Outcome, context: Any = "") -> None:
    assert not o.violations, f"{o.violations} for {context!r}:\n{o.output[-3000:]}"


# --- strategies from the field metadata -------------------------------------------------------
def _beyond(rng: Range) -> st.SearchStrategy[float]:
    lo, hi = rng.lo, rng.hi
    span = max(hi - lo, 1.0)
    return st.one_of(
        st.floats(lo - 10 * span, lo, allow_nan=False, exclude_max=not rng.lo_open),
        st.floats(hi, hi + 10 * span, allow_nan=False, exclude_min=not rng.hi_open),
        st.just(math.nextafter(lo, -math.inf)), st.just(math.nextafter(hi, math.inf)))


def numbers_for(f: dataclasses.Field) -> st.SearchStrategy[Any]:
    """Inside, at and beyond the field's range; NaN, +-inf, huge, tiny; ints for int fields."""
    rng: Range = f.metadata["range"]
    inside = st.floats(rng.lo, rng.hi, allow_nan=False, exclude_min=rng.lo_open,
                       exclude_max=rng.hi_open)
    if f.type in ("int", int):
        inside = st.integers(math.ceil(rng.lo), math.floor(rng.hi))
    edges = st.sampled_from([rng.lo, rng.hi])
    special = st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, -0.0,
                               1e-300, 10 ** 30, -(10 ** 30)])
    return st.one_of(inside, inside, edges, _beyond(rng), special)


def non_numbers() -> st.SearchStrategy[str]:
    return st.one_of(st.sampled_from(["", "abc", "1e", "0x10", "1,5", "--", "nan(1)", "1_0",
                                      "١٢", "1e99999", "9" * 5000, "\x00", " 3 "]),
                     st.text(max_size=20))


def names() -> st.SearchStrategy[str]:
    hostile = st.sampled_from(["../../escape", "a/b", "x" * 300, "x" * 65, ".", "..", ".hidden",
                               "-rf", "a\\b", "con", "a\x00b", "é", " ", "a b", "/abs",
                               "~", "$HOME", "a\nb", "x" * 64])
    return st.one_of(hostile, st.from_regex(NAME_RE, fullmatch=True), st.text(max_size=80))


def text_for(f: dataclasses.Field) -> st.SearchStrategy[str]:
    choices = f.metadata.get("choices")
    if f.name == "name":
        return names()
    if f.name == "profile":
        from moldgen.spec.designspec import PROFILE_NAMES

        cheap = [p for p in PROFILE_NAMES if SLOW or p not in EXPENSIVE["profile"]]
        return st.one_of(st.sampled_from(cheap), st.sampled_from(["missing.csv", "x.CSV", "",
                                                                  "/dev/null.csv"]),
                         st.text(max_size=30))
    if choices:
        cheap = [c for c in choices if SLOW or c not in EXPENSIVE.get(f.name, ())]
        return st.one_of(st.sampled_from(cheap), st.sampled_from(cheap), st.text(max_size=20))
    return st.text(max_size=40)


def value_for(f: dataclasses.Field) -> st.SearchStrategy[Any]:
    if f.metadata.get("range") is not None:
        return numbers_for(f)
    return text_for(f)


@st.composite
def spec_changes(draw, max_fields: int = 3, api: bool = False, group: str | None = None
                 ) -> dict[str, Any]:
    """A few fields (any of DesignSpec's, or of one ``group``: "model" for predict) with values
    from their metadata; for the Python API (``api``) also wrong types: strings, bools,
    lists, bytes, a 5000-digit int, an arbitrary object."""
    pool = [f for f in FIELDS if group is None or f.metadata.get("group") == group]
    chosen = draw(st.lists(st.sampled_from(pool), min_size=1, max_size=max_fields,
                           unique_by=lambda f: f.name))
    out = {}
    for f in chosen:
        if f.metadata.get("range") is not None:
            v = draw(st.one_of(numbers_for(f), numbers_for(f), numbers_for(f),
                               non_numbers()) if api else numbers_for(f))
        else:
            v = draw(text_for(f))
        if api and draw(st.integers(0, 9)) == 0:
            v = draw(st.sampled_from([True, [1], {"a": 1}, b"x", 10 ** 5000, object()]))
        out[f.name] = v
    return out


def cli_text(v: Any) -> str:
    if isinstance(v, float):
        return repr(v)
    return str(v)


def cli_args(changes: dict[str, Any]) -> list[str]:
    flags = {f.name: f.metadata["cli"] for f in FIELDS}
    args = []
    for k, v in changes.items():
        args += [flags[k], cli_text(v)]
    return args


def out_of_own_range(changes: dict[str, Any], *, numeric_only: bool = False,
                     api: bool = False) -> list[str]:
    """The CLI flags of the changed fields whose value is, by their own metadata alone, not
    acceptable (a number outside its range, a word outside its choices, a name breaking the
    rule). ``numeric_only``: only the numbers, which the spec checks first, so that an error
    must name one of them; ``api``: values are Python objects (a string is not a number)."""
    by_name = {f.name: f for f in FIELDS}
    bad = []
    for k, v in changes.items():
        f = by_name[k]
        md = f.metadata
        if md.get("range") is not None:
            if api and (isinstance(v, bool) or not isinstance(v, (int, float))):
                bad.append(md["cli"])
                continue
            if not api and f.type in ("int", int) and not re.fullmatch(r"[+-]?\d+",
                                                                    cli_text(v)):
                bad.append(md["cli"])  # click's integer type refuses '-0.0' before the spec
                continue
            try:
                x = float(v)
            except (TypeError, ValueError, OverflowError):
                bad.append(md["cli"])
                continue
            if isinstance(v, bool) or not md["range"].contains(x) or (
                    f.type in ("int", int) and x != int(x)):
                bad.append(md["cli"])
        elif numeric_only:
            continue
        elif not isinstance(v, str):
            bad.append(md["cli"])
        elif md.get("choices") and v not in md["choices"]:
            bad.append(md["cli"])
        elif md.get("pattern") is not None and v and not md["pattern"].fullmatch(v):
            bad.append(md["cli"])
    return bad


ALL_FLAGS = tuple(f.metadata["cli"] for f in FIELDS)


def names_a_parameter(line: str) -> bool:
    """An option (``--R``, ``--config``) or the SpecError form ``KEY = VALUE is invalid``
    (a file's unknown key, a CSV's column)."""
    import re

    return "--" in line or re.search(r"\S = .* is invalid: allowed ", line) is not None


def examples(default: int, slow: int | None = None) -> int:
    """A test's hypothesis budget: ``default`` in the default run, ``slow`` (50x) under
    HYPOTHESIS_PROFILE=slow."""
    return (slow if slow is not None else 50 * default) if SLOW else default
