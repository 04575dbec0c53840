"""The design and what it is made of: the one validated spec (:mod:`.designspec`), its fields
as data (:mod:`.schema`: the CLI's options, serve's form and /openapi.json, the fuzz strategies),
the layer stack as built (:mod:`.construction`), the plate models' strain profiles
(:mod:`.profiles`), the test coupon's dimensions (:mod:`.coupon`) and the TOML reader
(:mod:`.tomlfile`). The design templates are the repository's ``templates/`` folder, shipped as
``moldgen.templates``.

The lowest layer above :mod:`moldgen.constants` and :mod:`moldgen.errors`: it imports nothing
else of moldgen (pyproject.toml, ``[tool.importlinter]``).
"""

from moldgen.spec.designspec import (FIELD_NAMES, TEMPLATES, DesignSpec, load_spec,  # noqa: F401
                                     load_template)
