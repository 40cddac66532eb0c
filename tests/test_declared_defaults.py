"""A setting's default lives in its declaration only.

The settings of a walk (controller, estimator, sensors, plant, run and
survival) declare
their defaults; no other signature or field in ``wbc/`` may declare the
same default again: a second literal is a second definition that can go
stale. Read from the source with :mod:`ast`.
"""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path
from typing import Iterator

from wbc.app.config import WalkConfig
from wbc.control import settings
from wbc.model import sensor_specs
from wbc.simulation.plant_base import PlantSettings
from wbc.simulation.survival import SurvivalRule

WBC = Path(__file__).resolve().parents[1] / "wbc"
#: The dataclasses that declare the settings of a walk.
DECLARED = (settings.ControllerConfig, settings.QpConfig,
            settings.AngularMomentumConfig,
            settings.OrientationRecoveryConfig, settings.ServoLagConfig,
            settings.QpRecoveryConfig, settings.StepAdaptationConfig,
            settings.EstimatorConfig, sensor_specs.ImuSpec,
            sensor_specs.EncoderSpec, sensor_specs.ForceTorqueSpec,
            PlantSettings, WalkConfig, SurvivalRule)
#: Defaults that mean "none" or "unit" and so are everywhere.
COMMON = (0.0, 1.0)
#: Values that stand for one setting whatever the parameter's name.
DISTINCTIVE = {1e-3: "dt", 0.707: "zeta", 1e-6: "eps_abs",
               15.0: "max_tilt_deg"}


def _declared() -> dict[tuple[str, float], str]:
    """(field name, float default) -> the class declaring it."""
    out = {}
    for cls in DECLARED:
        for f in dataclasses.fields(cls):
            if type(f.default) is float and f.default not in COMMON:
                out[(f.name, f.default)] = cls.__name__
    return out


def _defaults(tree: ast.AST) -> Iterator[tuple[str, str, ast.expr]]:
    """(owner, name, default) of every parameter and dataclass field."""
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            a = node.args
            pos = a.posonlyargs + a.args
            pairs = list(zip(pos[len(pos) - len(a.defaults):], a.defaults))
            pairs += [(k, d) for k, d in zip(a.kwonlyargs, a.kw_defaults)
                      if d is not None]
            for arg, d in pairs:
                yield node.name, arg.arg, d
        elif isinstance(node, ast.ClassDef):
            for st in node.body:
                if isinstance(st, ast.AnnAssign) and st.value is not None \
                        and isinstance(st.target, ast.Name):
                    value = st.value
                    if isinstance(value, ast.Call) and isinstance(
                            value.func, ast.Name) and value.func.id == \
                            "setting" and value.args:
                        value = value.args[0]
                    yield node.name, st.target.id, value


def test_each_declared_default_is_the_only_literal_of_its_value():
    declared = _declared()
    assert ("dt", 1e-3) in declared and ("gamma", 10.0) in declared
    owners = {cls.__name__ for cls in DECLARED}
    again = []
    for path in sorted(WBC.rglob("*.py")):
        for owner, name, node in _defaults(ast.parse(path.read_text())):
            if not (isinstance(node, ast.Constant)
                    and type(node.value) is float):
                continue
            value = node.value
            if owner in owners and (name, value) in declared:
                continue  # the declaration itself
            what = declared.get((name, value))
            if what is None and value in DISTINCTIVE:
                what = f"{DISTINCTIVE[value]} (its distinctive value)"
            if what is not None:
                again.append(f"{path.relative_to(WBC.parent)}:"
                             f"{node.lineno} {owner} {name} = {value!r} "
                             f"(declared by {what})")
    assert again == []


def test_the_check_finds_a_second_literal(tmp_path):
    """The reader sees a second ``dt = 1e-3`` and a ``gamma = 10.0``."""
    tree = ast.parse("def f(x, dt=1e-3):\n    pass\n"
                     "class C:\n    gamma: float = setting(10.0)\n")
    found = {(owner, name, node.value)
             for owner, name, node in _defaults(tree)}
    assert found == {("f", "dt", 1e-3), ("C", "gamma", 10.0)}
