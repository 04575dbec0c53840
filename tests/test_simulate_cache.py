"""The simulation cache: a second call with the same design and options reads the result back
(the FE does not run: counted with a wrapped ``run.simulate``); any option that changes the
result misses; the callers (``--profile simulated``, the catalogue worker) go through it."""

from __future__ import annotations

import dataclasses

import pytest

from moldgen.simulate import cache, run
from moldgen.spec.designspec import DesignSpec

H = 1.5  # coarse mesh: the test is about the cache, not the FE


@pytest.fixture()
def counted(tmp_path, monkeypatch):
    """A fresh cache folder and a call counter on the real FE."""
    monkeypatch.setenv("MOLDGEN_CACHE_DIR", str(tmp_path / "cache"))
    calls = []
    real = run.simulate

    def wrapped(spec, **kw):
        calls.append(kw)
        return real(spec, **kw)
    monkeypatch.setattr(run, "simulate", wrapped)
    return calls


def _spec(**kw):
    return DesignSpec(R=20.0, **kw)


def test_second_call_hits_and_equals_the_first(counted, tmp_path):
    spec = _spec()
    a = cache.simulate(spec, pressures=[1.0], h=H)
    b = cache.simulate(spec, pressures=[1.0], h=H)
    assert len(counted) == 1
    da, db = a.to_dict(), b.to_dict()
    da.pop("elapsed_s"), db.pop("elapsed_s")
    assert da == db
    files = list((tmp_path / "cache").iterdir())
    assert len(files) == 1 and files[0].suffix == ".pkl"   # no temporary file left behind


BASE = dict(pressures=[1.0], h=H)


@pytest.fixture(scope="module")
def base_entry(tmp_path_factory):
    """The cache folder holding the one entry of ``_spec()`` under BASE, written once by a real
    miss (the parametrised test below copies it instead of re-running the FE each time)."""
    folder = tmp_path_factory.mktemp("base-cache") / "cache"
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MOLDGEN_CACHE_DIR", str(folder))
        cache.simulate(_spec(), **BASE)
    assert len(list(folder.iterdir())) == 1
    return folder


@pytest.mark.parametrize("change", [
    dict(pressures=[1.5]), dict(volumes=[0.1]), dict(h=2.0), dict(material="smooth-on-tds"),
    dict(channel_face="top"), dict(bond=0.4), dict(top_roof=1.5)])
def test_each_option_misses(counted, change, base_entry, tmp_path):
    import shutil

    shutil.copytree(base_entry, tmp_path / "cache")   # the fresh folder, holding BASE's entry
    spec = _spec()
    cache.simulate(spec, **BASE)
    assert len(counted) == 0            # BASE is cached ...
    opts = {**BASE, **change}
    if "volumes" in change:
        opts.pop("pressures")
    cache.simulate(spec, **opts)
    assert len(counted) == 1            # ... the changed option misses ...
    cache.simulate(spec, **opts)        # ... and that one is cached in turn
    assert len(counted) == 1


def test_design_change_misses_but_the_name_does_not(counted):
    spec = _spec()
    cache.simulate(spec, pressures=[1.0], h=H)
    renamed = dataclasses.replace(spec, name="other")
    sim = cache.simulate(renamed, pressures=[1.0], h=H)
    assert len(counted) == 1 and sim.spec.name == "other"
    cache.simulate(dataclasses.replace(spec, theta=1.0, name=""), pressures=[1.0], h=H)
    assert len(counted) == 2


def test_material_constants_not_just_the_name_are_keyed(counted):
    from moldgen.simulate.material import material

    spec = _spec()
    m = material("marechal-yeoh")
    cache.simulate(spec, pressures=[1.0], h=H, material=m)
    cache.simulate(spec, pressures=[1.0], h=H, material=m.scaled(1.5))
    assert len(counted) == 2


def test_corrupt_entry_is_a_miss_and_off_disables(counted, tmp_path, monkeypatch):
    spec = _spec()
    cache.simulate(spec, pressures=[1.0], h=H)
    (entry,) = (tmp_path / "cache").iterdir()
    entry.write_bytes(b"not a pickle")
    cache.simulate(spec, pressures=[1.0], h=H)
    assert len(counted) == 2
    monkeypatch.setenv("MOLDGEN_CACHE_DIR", "off")
    cache.simulate(spec, pressures=[1.0], h=H)
    cache.simulate(spec, pressures=[1.0], h=H)
    assert len(counted) == 4


def test_profile_simulated_and_catalogue_worker_use_it(counted, tmp_path, monkeypatch):
    from moldgen.catalogue import worker
    from moldgen.simulate.profile import simulated_profile

    spec = _spec()
    simulated_profile(spec)
    p2 = simulated_profile(spec)
    assert len(counted) == 1 and p2.name == "simulated"
    work = tmp_path / "w"
    work.mkdir()
    opts = {"pressure_kpa": [0.0, 1.0], "mesh_size_mm": H}
    r1 = worker._simulate_one(spec, work, opts)
    r2 = worker._simulate_one(spec, work, opts)
    assert len(counted) == 2 and r1 == r2


@pytest.mark.parametrize("value", ["", "  "])
def test_empty_cache_dir_is_the_default_not_the_current_directory(monkeypatch, tmp_path, value):
    """``MOLDGEN_CACHE_DIR=`` (empty) reads as unset: the user cache folder, never ``Path('')``
    (the current directory, where a stray cache file was found in a checkout's root)."""
    monkeypatch.setenv("MOLDGEN_CACHE_DIR", value)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache.cache_dir() == tmp_path / "xdg" / "moldgen" / "simulate"
