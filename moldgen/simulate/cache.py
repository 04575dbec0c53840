"""An on-disk cache of section simulations, shared by every caller of the FE that may meet the same
design twice (``catalogue --simulate``, ``--profile simulated``, ``design --by simulate``,
``calibrate actuator``).

``simulate(spec, ...)`` has the signature of :func:`moldgen.simulate.run.simulate` and returns an
equal :class:`~moldgen.simulate.state.Simulation`; a second call with the same design and options
reads it back instead of running the FE.

Key: ``spec.digest(moldgen.__version__)`` (the resolved design without its name), the simulate
options (loads and their kind, mesh size, material constants, channel face, bond film, top roof)
and a digest of the source of the modules that compute the result (:data:`CODE_MODULES`), so an
edit of the FE, the section, the materials or the layout misses instead of returning a stale
answer under an unchanged version number.

Where: ``$MOLDGEN_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/moldgen/simulate`` (default
``~/.cache/moldgen/simulate``) -- the user cache dir, not ``out/``: ``--profile simulated`` runs
from commands that have no output folder (``predict``, ``design``), and one cache serves them,
every catalogue and every output folder alike (a catalogue stores its own ``simulate.json`` in
each design's folder anyway). ``MOLDGEN_CACHE_DIR=off`` (or ``0``/``none``) disables it.

Entries are pickles of the frozen result (the exact objects back, floats bit for bit), written
atomically (a temporary file in the same folder, then ``os.replace``), so concurrent catalogue
workers never read half a file; an unreadable entry is a miss. Nothing is evicted: the entries
are small (tens of kB) and the folder may be deleted at any time.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import pickle
import tempfile
from functools import lru_cache
from pathlib import Path
from typing import Callable, Sequence

from moldgen import constants as C

#: Bumped when the stored format changes (2: Simulation.stability, issue 24).
CACHE_FORMAT = 2
#: The modules whose source determines a simulation's result (relative to the package).
CODE_MODULES = ("simulate/run.py", "simulate/state.py", "simulate/stops.py",
                "simulate/problem.py", "simulate/arclength.py", "simulate/fe.py",
                "simulate/forms.py", "simulate/membrane.py", "simulate/pressure.py",
                "simulate/linsolve.py", "simulate/newton.py", "simulate/section.py",
                "simulate/crossing.py", "simulate/material.py", "simulate/material_file.py",
                "simulate/hyperelastic.py", "simulate/constitutive.py",
                "simulate/constitutive_axi.py", "simulate/stability.py",
                "simulate/harmonic_terms.py", "simulate/spectrum.py",
                "simulate/stability_const.py", "simulate/bifurcation.py", "spec/construction.py",
                "geometry/layout.py", "geometry/channel_volume.py", "constants.py",
                "spec/designspec.py")
_OFF = ("off", "0", "none", "no", "false")


def cache_dir() -> Path | None:
    """The cache folder (None: caching is off). An empty ``MOLDGEN_CACHE_DIR`` is unset (it
    would otherwise be the current directory, which a cache file must never land in)."""
    env = os.environ.get("MOLDGEN_CACHE_DIR")
    if env is not None and env.strip():
        if env.strip().lower() in _OFF:
            return None
        return Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "moldgen" / "simulate"


@lru_cache(maxsize=1)
def code_digest() -> str:
    import moldgen

    root = Path(moldgen.__file__).parent
    h = hashlib.sha256()
    for rel in CODE_MODULES:
        p = root / rel
        h.update(rel.encode())
        h.update(p.read_bytes() if p.exists() else b"")
    return h.hexdigest()[:16]


def _material_key(material) -> dict:
    from moldgen.simulate.material import Material, material as get_material

    mat = material if isinstance(material, Material) else get_material(material)
    return {"name": mat.name, "c": list(mat.c), "bulk_ratio": mat.bulk_ratio,
            "model": mat.model, "shape": list(mat.shape or ()), "max_stretch": mat.max_stretch}


def cache_key(spec, *, pressures=None, volumes=None, material=None, h=C.SIM_DEFAULT_H_MM,
              channel_face="bonded", bond=None, top_roof=None, then_pressures=None,
              stability=True, stop_at_bifurcation=False) -> str:
    """The cache key of a simulation (hex)."""
    import moldgen
    from moldgen.simulate.material import DEFAULT_MATERIAL

    loads = {"pressure_kpa": None if pressures is None else [float(v) for v in pressures],
             "input_volume_ml": None if volumes is None else [float(v) for v in volumes],
             "then_pressure_kpa": (None if then_pressures is None
                                   else [float(v) for v in then_pressures])}
    blob = json.dumps({"format": CACHE_FORMAT, "code": code_digest(),
                       "spec": spec.digest(moldgen.__version__), "loads": loads,
                       "material": _material_key(DEFAULT_MATERIAL if material is None
                                                 else material),
                       "h": float(h), "channel_face": channel_face,
                       "bond": None if bond is None else float(bond),
                       "top_roof": None if top_roof is None else float(top_roof),
                       "stability": bool(stability),
                       "stop_at_bifurcation": bool(stop_at_bifurcation)},
                      sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:32]


def _read(path: Path):
    try:
        with open(path, "rb") as fh:
            return pickle.load(fh)
    except (OSError, EOFError, pickle.UnpicklingError, AttributeError, ImportError,
            TypeError, ValueError):
        return None


def _write(path: Path, sim) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".pkl")
        try:
            with os.fdopen(fd, "wb") as fh:
                pickle.dump(sim, fh, protocol=pickle.HIGHEST_PROTOCOL)
            os.replace(tmp, path)
        except BaseException:
            try:
                os.unlink(tmp)
            except OSError:
                pass
            raise
    except OSError:
        pass  # a read-only or full disk costs the next caller a run, nothing else


def simulate(spec, *, pressures: Sequence[float] | None = None,
             volumes: Sequence[float] | None = None, material=None,
             h: float = C.SIM_DEFAULT_H_MM, channel_face: str = "bonded",
             bond: float | None = None, top_roof: float | None = None,
             progress: Callable[[float], None] | None = None,
             then_pressures: Sequence[float] | None = None, stability: bool = True,
             stop_at_bifurcation: bool = False):
    """:func:`moldgen.simulate.run.simulate` through the cache (see the module docstring)."""
    from moldgen.simulate import run
    from moldgen.simulate.state import Simulation
    from moldgen.simulate.material import DEFAULT_MATERIAL

    material = DEFAULT_MATERIAL if material is None else material
    opts = dict(pressures=pressures, volumes=volumes, material=material, h=h,
                channel_face=channel_face, bond=bond, top_roof=top_roof,
                then_pressures=then_pressures, stability=stability,
                stop_at_bifurcation=stop_at_bifurcation)
    root = cache_dir()
    if root is None:
        return run.simulate(spec, progress=progress, **opts)
    path = root / f"{cache_key(spec, **opts)}.pkl"
    sim = _read(path)
    if sim is not None and isinstance(sim, Simulation):
        if progress:
            progress(1.0)
        return dataclasses.replace(sim, spec=spec)  # the same design, perhaps under another name
    sim = run.simulate(spec, progress=progress, **opts)
    _write(path, sim)
    return sim
