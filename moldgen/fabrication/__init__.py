"""What the bench needs besides the moulds: the casting sheet (:mod:`.casting`), its bench
procedure (:mod:`.procedure`), the sheet's cutting outline (:mod:`.outline`), the build plate's
arrangement (:mod:`.plate`), print preparation (:mod:`.printprep`) and the design's pictures
(:mod:`.preview`).

Above the prediction (the sheet quotes it), the section FE, the geometry and the file formats;
below the build pipeline (pyproject.toml, ``[tool.importlinter]``).
"""
