"""Inverse design: a design for a target rim angle or cavity volume, by the plate models
(:mod:`.inverse`, refined under a fuller tier by :mod:`.refine`) or by the section FE of the
moulds as built (:mod:`.simdesign`, ``moldgen design``'s default; its free parameters
:mod:`.simparams`, its records :mod:`.simresult`, its one-parameter searches :mod:`.simsearch`).

Above the prediction, the FE, the plate models and the spec; it builds nothing (pyproject.toml,
``[tool.importlinter]``).
"""
