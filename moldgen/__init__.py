"""moldgen: parametric moulds and analytic predictions for pneumatic soft doming actuators.

The science is Tang & Yin, *Design of Multifunctional Soft Doming Actuator for Soft Machines*.

The Python API (README, "Python API")::

    from moldgen import DesignSpec, build, load_template, predict
    spec = load_template("gripper")
    predict(spec).phi_deg                    # the moulds as built at 4 mL (section FE)
    result = build(spec, out="out/gripper")  # moulds, 3MF, casting sheet, report.json

Importing this package is cheap: every name below is imported on first use (``predict`` imports
numpy and the FE, ``build`` the CAD kernel only when it builds), so ``moldgen --help`` and
``moldgen predict`` load neither manifold3d nor trimesh.
"""

__version__ = "0.1.0"

from moldgen.errors import MoldgenError, SpecError  # noqa: E402  (light: re-exported)

#: public name -> (module, attribute); ``build`` is the module :mod:`moldgen.build` itself,
#: which is callable (``build(spec, out=...)``).
_LAZY = {
    "DesignSpec": ("moldgen.spec.designspec", "DesignSpec"),
    "load_template": ("moldgen.spec.designspec", "load_template"),
    "load_spec": ("moldgen.spec.designspec", "load_spec"),
    "TEMPLATES": ("moldgen.spec.designspec", "TEMPLATES"),
    "predict": ("moldgen.prediction", "predict"),
    "DesignPrediction": ("moldgen.prediction", "DesignPrediction"),
    "build": ("moldgen.build", None),
    "build_design": ("moldgen.build", "build_design"),
    "BuildOptions": ("moldgen.result", "BuildOptions"),
    "BuildResult": ("moldgen.result", "BuildResult"),
}

__all__ = ["MoldgenError", "SpecError", "__version__", *_LAZY]


def __getattr__(name: str):
    if name not in _LAZY:
        raise AttributeError(f"module 'moldgen' has no attribute {name!r}")
    import importlib

    mod_name, attr = _LAZY[name]
    mod = importlib.import_module(mod_name)
    value = mod if attr is None else getattr(mod, attr)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
