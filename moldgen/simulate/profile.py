"""``--profile simulated``: the misfit profile of the plate models from the section FE.

The paper feeds its plate model with the DIC-measured radial strain of the top surface at a
4 mL input; this is the same quantity from the simulation (default material and mesh, the
channel as moulded), so every model tier can run on a design nobody has built. It runs the FE
(~5-20 s for R = 38 mm on 2 cores) through the simulation cache (moldgen.simulate.cache), so a
design's second use reads it back.
"""

from __future__ import annotations

import numpy as np

from moldgen import constants as C


def simulated_profile(spec, *, volume_ml: float = C.SIM_PROFILE_VOLUME_ML, sim=None,
                      material=None, step=None):
    """The profile from ``sim``'s ``step`` (default its last), or from a cached run to
    ``volume_ml`` when ``sim`` is None."""
    from moldgen.profiles import Profile, from_table
    from moldgen.simulate.cache import simulate

    if sim is None:
        kw = {} if material is None else {"material": material}
        sim = simulate(spec, volumes=[volume_ml], **kw)
    st = sim.steps[-1] if step is None else step
    r = np.asarray(st.strain_top[0])
    e = np.asarray(st.strain_top[1])
    xs = np.concatenate(([spec.rin], r, [1.0]))
    es = np.concatenate(([e[0]], e, [e[-1]]))
    tab = from_table(xs, es, name="simulated")
    warn = ()
    if abs(st.input_volume_ml - volume_ml) > 1e-6:
        warn = (f"simulation stopped at {st.input_volume_ml:.3g} mL before {volume_ml:g} mL "
                f"({sim.stopped}); the profile is the last converged one",)
    desc = (f"simulated top-surface strain at V_in = {st.input_volume_ml:.3g} mL "
            f"(P = {st.pressure_kpa:.3g} kPa; {sim.material.name}, mesh "
            f"{sim.mesh['size_mm']:g} mm, channel on the {sim.section.channel_face} face)")
    return Profile("simulated", tab.x, tab.e0, tab.e1, desc, warnings=warn,
                   peak_r_over_R=float(r[int(np.argmax(e))]))
