"""``--profile simulated``: the misfit profile of the plate models from the section FE.

The paper feeds its plate model with the DIC-measured radial strain of the top surface at a
4 mL input; this is the same quantity from the simulation (default material and mesh, the
channel as moulded), so every model tier can run on a design nobody has built. It runs the FE
(~5-20 s for R = 38 mm on 2 cores) through the simulation cache (moldgen.simulate.cache), so a
design's second use reads it back.
"""

from __future__ import annotations


from moldgen import constants as C


def simulated_profile(spec, *, volume_ml: float = C.SIM_PROFILE_VOLUME_ML, sim=None,
                      material=None, step=None):
    """The profile from ``sim``'s ``step`` (default its last), or from a cached run to
    ``volume_ml`` when ``sim`` is None (moldgen.spec.profiles.from_simulation reads it)."""
    from moldgen.simulate.cache import simulate
    from moldgen.spec.profiles import from_simulation

    if sim is None:
        kw = {} if material is None else {"material": material}
        sim = simulate(spec, volumes=[volume_ml], **kw)
    return from_simulation(spec, sim, step=step, volume_ml=volume_ml)
