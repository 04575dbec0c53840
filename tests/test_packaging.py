"""What the wheel ships: every package of the source tree, and the templates as package data.

(``.ci/run`` builds the wheel, installs it into a fresh venv and builds a template from there.)
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import moldgen
from moldgen.spec.designspec import TEMPLATES, load_template, template_path

ROOT = Path(__file__).resolve().parents[1]


def _config() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_every_package_is_listed():
    st = _config()["tool"]["setuptools"]
    found = {".".join(p.parent.relative_to(ROOT).parts)
             for p in (ROOT / "moldgen").rglob("__init__.py")}
    assert set(st["packages"]) == found | {"moldgen.templates"}
    assert st["package-dir"] == {"moldgen.templates": "templates"}
    assert "*.toml" in st["package-data"]["*"] and "*.html" in st["package-data"]["*"]


def test_templates_load_as_package_data():
    for name in TEMPLATES:
        path = template_path(name)
        assert Path(str(path)).parent.name == "templates" and path.is_file()
        assert load_template(name).name == name


def test_spdx_licence():
    assert _config()["project"]["license"] == "MIT"


def test_lazy_api():
    import subprocess
    import sys

    code = ("import sys, moldgen\n"
            "from moldgen import DesignSpec, build, predict, load_template, load_spec\n"
            "assert callable(build) and build.build_design\n"
            "heavy = [m for m in ('manifold3d', 'trimesh', 'scipy') if m in sys.modules]\n"
            "assert not heavy, heavy\n")
    subprocess.run([sys.executable, "-c", code], check=True)
    assert moldgen.DesignSpec is __import__("moldgen.spec.designspec").spec.DesignSpec
