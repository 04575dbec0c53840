"""Values shared by several modules, each with the reason for its value.

What stays here: material data (Ecoflex 00-50, PLA) and printer data (Ultimaker 2+) that
several modules read; the silicone and mould-feature limits the spec, layout, port and moulds
all check or build with; the casting figures both the casting sheet and the bench procedure
print; the range-parsing tolerances of the catalogue grid and the simulate sweeps; and the
section-FE defaults and limits shared by the CLI, the builder and the simulation. A value used
by one module lives next to the code that uses it (e.g. the plate-FE mesh in
:mod:`moldgen.model.fe`, the fitted material constants in :mod:`moldgen.simulate.material`).

Lengths are in mm, angles in degrees, moduli in kPa, densities in g/cm^3 unless a name says
otherwise.
"""

from __future__ import annotations

# --- Material: Ecoflex 00-50 (Smooth-On technical bulletin) -----------------------------------
#: Secant modulus at 100 % strain from the Smooth-On TDS (12 psi = 82.7 kPa). The doming angle
#: depends only on E_f/E_s, and the paper assumes E_f = E_s, so the absolute value cancels.
ECOFLEX_0050_E_KPA = 82.7
#: Nearly incompressible silicone; 0.5 itself is allowed (plate theory stays finite there).
ECOFLEX_0050_NU = 0.49
#: Specific gravity 1.07 (Smooth-On TDS), used for silicone mass per layer.
ECOFLEX_0050_DENSITY_G_CM3 = 1.07
#: Pot life at 23 C (Smooth-On TDS), minutes.
ECOFLEX_0050_POT_LIFE_MIN = 18.0
#: The paper's cure: 70 C for 2 h; bond: thin Ecoflex layer, 70 C for 1 h (Experimental Section).
PAPER_CURE_C, PAPER_CURE_H = 70.0, 2.0
PAPER_BOND_C, PAPER_BOND_H = 70.0, 1.0

# --- Printer: Ultimaker 2+ ----------------------------------------------------------------
#: Build volume (Ultimaker 2+ specification), mm.
ULTIMAKER2P_BUILD_MM = (223.0, 223.0, 205.0)
#: Standard nozzle; three lines make the thinnest wall/floor we accept.
NOZZLE_MM = 0.4
#: 1.2 mm, three extrusion lines; rounded because 3 * 0.4 is 1.2000000000000002 in floating
#: point, which would reject a typed --mould-wall 1.2.
MIN_MOULD_WALL_MM = round(3 * NOZZLE_MM, 9)
#: Finest layer height the Ultimaker 2+ prints; no point in a chord tolerance far below it.
FINEST_LAYER_MM = 0.06

# --- Silicone features: thin skins leak ------------------------------------------------------
#: Minimum silicone roof over the channel, wall between turns and margin; Ecoflex skins under
#: about 1 mm tear or leak at 30-40 kPa, so 1.5 mm leaves room for FDM surface roughness.
MIN_SILICONE_ROOF_MM = 1.5
MIN_SILICONE_WALL_MM = 1.5
MIN_SILICONE_MARGIN_MM = 1.5
#: Channel narrower/lower than this does not demould cleanly from an FDM rib.
MIN_CHANNEL_MM = 1.0

# --- Slicer (CuraEngine) ------------------------------------------------------------------------
#: Filament diameter of the Ultimaker 2+ (its spec; ``material_diameter`` = 2.85 in Ultimaker's
#: ultimaker2_plus_extruder_0.def.json), mm. Converts CuraEngine's filament volume to a length.
UM2P_FILAMENT_DIAMETER_MM = 2.85
#: PLA density, g/cm^3 (Ultimaker PLA technical data sheet: 1.24 g/cm^3; generic PLA 1.24-1.25).
PLA_DENSITY_G_CM3 = 1.24

# --- Casting sheet -----------------------------------------------------------------------------
#: Thickness of the fresh Ecoflex film brushed on to bond the layers (the paper glues the layers
#: "with Ecoflex 00-50"): what a brushed, then pressed, coat of Ecoflex 00-50 leaves (estimate),
#: mm. It cures into the strain-limiting layer, so the bottom layer is poured this much thinner
#: than h_f (layer + film = h_f; see moldgen.geometry.nest).
BOND_FILM_MM = 0.3
#: Smooth-On's instructions: mix A and B for 3 minutes, scraping sides and bottom.
ECOFLEX_MIX_MIN = 3.0
#: Vacuum degassing at ~29 inHg until the mix rises, breaks and falls (Smooth-On: a few minutes).
ECOFLEX_DEGAS_MIN = 3.0
#: A thin, steady stream into one low point of the mould, so the mix runs into the ribs ahead of
#: trapped air: about 10 cm^3 per minute by hand (estimate).
POUR_RATE_CM3_MIN = 10.0
#: Room-temperature cure of Ecoflex 00-50 at 23 C (Smooth-On technical bulletin: 3 h); 4 h is
#: the margin we tell users (and the figure for the softer Ecoflex grades), cooler rooms take longer.
ECOFLEX_0050_RT_CURE_H = 3.0
ECOFLEX_RT_CURE_ADVISED_H = 4.0

# --- Ranges start:stop:step (catalogue grid, simulate sweeps) ---------------------------------
#: A range ``start:stop:step`` includes ``stop`` when it lies within this many steps of a grid
#: point: float steps such as 0.1 accumulate ~1e-16 relative error per step, far below 1e-9,
#: while a user's stop that is genuinely off-grid (3.1 for step 0.75) is far above it.
GRID_RANGE_REL_TOL = 1e-9
#: Values per grid axis: a guard against a mistyped step (0:38:0.0001) expanding to millions of
#: CSG builds; 1000 x a few seconds per design is already days of work.
GRID_MAX_VALUES = 1000

# --- Moulds and cast features (mould pipeline) ------------------------------------------------
#: Ribs and cores start this far *inside* the mould floor, and cutting solids overshoot the faces
#: they open by this much, so no two solids in a union/difference share a coplanar face (exactly
#: coplanar faces are where CSG leaves slivers). Less than the thinnest floor (1.2 mm).
CSG_OVERLAP_MM = 0.5
#: How far the pin's tip is pushed into its socket (it is a press fit there, so the pin's void
#: and the channel's rib overlap: silicone cannot close the port off from the channel), and the
#: free depth left beyond the tip so a pin printed a little long still seats on its head.
PIN_ENGAGE_MM = 1.0
PIN_TIP_GAP_MM = 0.25
#: The socket is this much smaller in diameter than the pin: a printed press fit (FDM holes
#: print 0.1-0.2 mm undersize, so the designed 0.1 mm is a snug push, not a forced one).
PIN_PRESS_FIT_MM = 0.1
#: The bore through the mould wall is this much larger in diameter than the pin: a slip fit, so
#: the pin slides in to its head and pulls out after the cure without tearing the port ...
PIN_SLIP_FIT_MM = 0.2
#: ... except over this length at the wall's inner face, a press-fit lip (PIN_PRESS_FIT_MM): it
#: seals the bore round the pin, so no silicone creeps into the bore and the port's mouth is
#: clean; 1 mm of PLA lip scrapes along the pin as it goes in without binding.
PIN_SEAL_MM = 1.0
#: The port's riser (where the pin meets the channel rib) starts this far behind the spiral's
#: end section, so the rib sweep and the riser overlap instead of sharing a face.
RISER_OVERLAP_MM = 0.1

# --- Casting control: fill levels, headroom, draft, nest ------------------------------------
#: Mould wall above the cast level: room for the meniscus and to pull a vacuum on the filled
#: mould (bubbles caught between the ribs rise and break instead of spilling over the brim).
HEADROOM_MM = 2.5
#: The top mould's cavity widens by this much at the fill level: a ledge one nozzle line wide
#: that is plain to see, to pour to (and its height is exactly the cast level).
FILL_STEP_MM = 0.4
#: Radial clearance of the bonding nest round the cured top layer (and of the nest's core in
#: the annulus hole). Each printed mould's radius is within about +-0.1 mm (UM2+, 0.4 mm
#: nozzle), so 0.3 mm lets a soft layer drop in without being squeezed into a wave even when
#: both prints err against it, while the worst offset it allows costs ~1.4 % of the bond area
#: (about 110 mm^2 per mm of offset on a 2308 mm^2 face) and leaves no visible step at the rim.
NEST_CLEARANCE_MM = 0.3
#: Depth of the nest above the bottom layer's fill level: the cured top layer (9 mm in the
#: paper) is held over 4 mm of its rim, enough to keep it from tilting as it is pressed down.
NEST_DEPTH_MM = 4.0

# --- Channel-resolved FE (moldgen.simulate) ----------------------------------------------------
#: The default material: the best stable fit over the whole curve (docs/material.md: Ogden
#: N=2, 2.8 % RMS relative error; Yeoh 10.6 %, Gent 28 %, neo-Hookean 48 %).
ECOFLEX_0050_DEFAULT_FIT = "marechal-ogden2"
#: Atmospheric pressure for the isothermal syringe model (Boyle), kPa.
#: Standard atmosphere, kPa: the pressure of the air trapped under an adhesion actuator.
ATMOSPHERE_KPA = 101.325
#: The run stops once a skin balloons: when the meridional stretch of the top or bottom face (the
#: outside of the roof or the floor over a channel) passes 2, i.e. 100 % strain, the end of the
#: range the material was fitted on. A smooth, mesh-converged measure; the largest principal
#: stretch sits at the channel's re-entrant corners, grows on refinement, and is only reported.
SIM_MAX_SURFACE_STRETCH = 2.0
#: Default FE element size, mm (chosen from the mesh ladder of benchmarks/simulate.py in
#: docs/benchmarks.md: the swimmer with its sheet, against 0.375 mm, phi at 4 mL 0.43 %,
#: channel volume 0.04 %, stop pressure 0.0 %; 0.75 mm: 0.21 %, 0.02 %, 1.4 % at 1.6x the time).
SIM_DEFAULT_H_MM = 1.0
#: ``--profile simulated``: the simulated top-surface strain at this injected air volume, mL --
#: the paper's DIC profiles (Fig 3d, 4c, S1, S3) are all measured at a 4 mL input.
SIM_PROFILE_VOLUME_ML = 4.0
#: Accepted ``--mesh-size``, mm: below 0.2 mm the swimmer section has > 150 000 dofs (minutes per
#: step on 2 cores, and far below the 1 % mesh-convergence size); above 5 mm a 1 mm layer and a
#: 3 mm channel are one element across even with the 2-element minimum.
SIM_MESH_SIZE_RANGE_MM = (0.2, 5.0)
#: The section FE's size bound, in elements: its memory grows with them (peak RSS, cache off,
#: 2 cores: ``moldgen predict --R 1000`` 2.24 GB at 17 388 elements (1.5 mm), 3.7 GB at 28 448
#: (h_s = 20 mm), past 19.6 GB at 113 768 (h_s = 100 mm) when stopped at 300 s; ``moldgen
#: simulate --template swimmer --mesh-size 0.2 --volume 4`` 2.40 GB at 17 380; the
#: hostile-input suites' bound is 3 GB). Every template fits at every size allowed (17 380
#: elements at most, the swimmer at 0.2 mm). A finer mesh is refused, naming the finest size
#: that fits (``moldgen.simulate.section.check_elements``); a section past it even at the
#: coarsest size (the 2 elements kept across each channel: R = 1000 mm with h_s = 100 mm has
#: 30 392 at 5 mm, 4.15 GB) is refused naming --R/--hs. The as-built verdict coarsens its mesh
#: to the bound instead of refusing a finer one.
SIM_MAX_ELEMENTS = 20_000
