"""Calibration from the bench: the silicone's constants from a pulled coupon (:mod:`.coupon`,
``moldgen calibrate coupon``) and the material scale (and the sheet's stiffness) from a measured
actuator (:mod:`.actuator`, ``moldgen calibrate actuator``; its bench data read and checked by
:mod:`.actuator_data`, its material.toml and picture made by :mod:`.actuator_files`).

Above the section FE and the spec; independent of design and measure (pyproject.toml,
``[tool.importlinter]``).
"""
