"""Constants of the harmonic stability analysis (moldgen.simulate.stability)."""

#: the harmonics checked along a run
HARMONICS = (1, 2, 3, 4)
#: the cos group (rr, rz, zr, zz, tt) and the sin group (r-Theta, z-Theta, Theta-r, Theta-z) of
#: dF, as (i, J) with r = 0, z = 1, theta = 2 (the section FE's order)
COS_COMP = ((0, 0), (0, 1), (1, 0), (1, 1), (2, 2))
SIN_COMP = ((0, 2), (1, 2), (2, 0), (2, 1))
