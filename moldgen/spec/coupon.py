"""The test coupon's dimensions, in one place: the coupon mould (moldgen.geometry.coupon), the
casting sheet's bench procedure and ``moldgen calibrate coupon`` (its ``--gauge-mm``,
``--width-mm`` and ``--thickness-mm`` defaults) all read them from here.

A dumbbell after ASTM D412 die C (ASTM D412-16, *Vulcanized Rubber and Thermoplastic
Elastomers -- Tension*, Fig. 2, die C: overall length 115 mm, tab width A = 25 mm, narrow
section W = 6 mm wide and D = 33 mm long, transition radii E = 14 mm and F = 25 mm; bench
marks 25 mm apart on the narrow section, 10.2 / 11.1.5), moulded directly to shape as D412
11.1.4 allows, 3 mm thick (11.1.1: 1.3-3.3 mm; 3 mm is the usual die C specimen). Nothing is
imported here.
"""

from __future__ import annotations

#: Overall length, mm (D412 die C: 115 mm minimum).
OVERALL_LENGTH_MM = 115.0
#: Width of the tabs (grip ends), mm (die C "A").
TAB_WIDTH_MM = 25.0
#: Width and length of the narrow (gauge) section, mm (die C "W" and "D").
WIDTH_MM = 6.0
NARROW_LENGTH_MM = 33.0
#: Transition radii, mm: the concave one meeting the narrow section (die C "E") and the convex
#: one meeting the tab (die C "F").
RADIUS_NARROW_MM = 14.0
RADIUS_TAB_MM = 25.0
#: Distance between the gauge marks, mm (D412 bench marks for die C), centred on the coupon.
GAUGE_MM = 25.0
#: Cast thickness, mm.
THICKNESS_MM = 3.0
#: The hanging hole in each tab (a printed pin in the mould), mm: a 4 mm hole takes an S-hook,
#: a paper clip or a force gauge's hook; centred on the tab's straight part.
HANG_HOLE_MM = 4.0
