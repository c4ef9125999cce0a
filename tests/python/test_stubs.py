"""The checked-in type stubs of graspxfer._core (python/graspxfer/_core/*.pyi) match the built
extension, and the installed package ships them next to py.typed."""

from __future__ import annotations

import ast
import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

import graspxfer

ROOT = Path(__file__).resolve().parents[2]
CHECKED_IN = ROOT / "python" / "graspxfer" / "_core"


def test_the_package_ships_the_stubs_next_to_py_typed():
    here = Path(graspxfer.__file__).parent
    assert (here / "py.typed").is_file()
    shipped = sorted(p.name for p in (here / "_core").glob("*.pyi"))
    assert shipped == sorted(p.name for p in CHECKED_IN.glob("*.pyi"))
    assert "__init__.pyi" in shipped


@pytest.mark.skipif(
    importlib.util.find_spec("pybind11_stubgen") is None, reason="pybind11-stubgen (the [test] extra) not installed"
)
def test_checked_in_stubs_match_the_built_extension(tmp_path):
    run = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "gen_stubs.py"), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        import gen_stubs
    finally:
        sys.path.remove(str(ROOT / "scripts"))
    diff = gen_stubs.differences(CHECKED_IN, tmp_path)
    assert not diff, (
        "the checked-in stubs python/graspxfer/_core/*.pyi are stale (the bindings changed): "
        "rebuild, run `python scripts/gen_stubs.py` and commit the result.\n" + "".join(diff[:80])
    )


def _stub_classes_with_field_keys():
    """(file name, ClassDef, _field_keys) of every class of the checked-in stubs that has _field_keys."""
    found = []
    for path in sorted(CHECKED_IN.glob("*.pyi")):
        for cls in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(cls, ast.ClassDef):
                continue
            for node in cls.body:
                if isinstance(node, ast.AnnAssign) and getattr(node.target, "id", None) == "_field_keys":
                    found.append((path.name, cls, ast.literal_eval(node.value)))
    return found


def _init(cls: ast.ClassDef) -> ast.FunctionDef:
    (init,) = [n for n in cls.body if isinstance(n, ast.FunctionDef) and n.name == "__init__"]
    return init


def _property_types(cls: ast.ClassDef) -> dict[str, str]:
    """What each attribute accepts: its setter's parameter type, else its getter's return type."""
    getters, setters = {}, {}
    for n in cls.body:
        if not isinstance(n, ast.FunctionDef):
            continue
        for d in n.decorator_list:
            if getattr(d, "id", None) == "property":
                getters[n.name] = ast.unparse(n.returns)
            elif getattr(d, "attr", None) == "setter":
                setters[n.name] = ast.unparse(n.args.args[1].annotation)
    return {**getters, **setters}


def test_checked_in_stubs_are_valid_python():
    # pybind11-stubgen writes members named like keywords (the alias `lambda`, enum members `None`);
    # scripts/gen_stubs.py drops them, or no type checker could read the file
    for path in sorted(CHECKED_IN.glob("*.pyi")):
        ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


def test_no_options_class_has_a_kwargs_constructor():
    classes = _stub_classes_with_field_keys()
    assert len(classes) >= 20, [c.name for _, c, _ in classes]
    assert {"QualityOptions", "PlannerConfig", "NonrigidOptions"} <= {c.name for _, c, _ in classes}
    kwargs = [f"{name}:{cls.name}" for name, cls, _ in classes if _init(cls).args.kwarg is not None]
    assert not kwargs, f"options classes still stubbed as __init__(self, **kwargs): {kwargs}"


@pytest.mark.parametrize(
    "stub, name, expected",
    [
        (
            "quality.pyi",
            "QualityOptions",
            {
                "friction": "typing.SupportsFloat | typing.SupportsIndex",
                "friction_cone_edges": "typing.SupportsInt | typing.SupportsIndex",
                "oriented_normals": "bool",
                "centre_of_mass": "typing.Annotated[numpy.typing.ArrayLike, numpy.float64, '[3, 1]'] | None",
            },
        ),
        (
            "planner.pyi",
            "PlannerConfig",
            {
                "num_threads": "typing.SupportsInt | typing.SupportsIndex",
                "quality": "graspxfer._core.quality.QualityOptions",
            },
        ),
    ],
)
def test_options_constructors_are_typed_keyword_only(stub, name, expected):
    ((cls, keys),) = [(c, k) for s, c, k in _stub_classes_with_field_keys() if s == stub and c.name == name]
    args = _init(cls).args
    assert [a.arg for a in args.args] == ["self"]
    assert not args.posonlyargs and args.vararg is None and args.kwarg is None
    assert [a.arg for a in args.kwonlyargs] == list(keys)
    types = _property_types(cls)
    assert {a.arg: ast.unparse(a.annotation) for a in args.kwonlyargs} == {k: types[k] for k in keys}
    for param, type_ in expected.items():
        assert types[param] == type_
    assert all(isinstance(d, ast.Constant) and d.value is Ellipsis for d in args.kw_defaults)


def test_options_constructors_take_keywords_only_at_run_time():
    # what the stubs say: keyword-only, and only the attributes of _field_keys
    from graspxfer.quality import QualityOptions

    assert QualityOptions(friction=0.25).friction == 0.25
    with pytest.raises(TypeError):
        QualityOptions(0.5)
    with pytest.raises(graspxfer.UnknownOptionError, match="nonsense"):
        QualityOptions(nonsense=1)
