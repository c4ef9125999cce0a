"""pytest set-up shared by the Python tests."""

import builtins

import pytest

# The hardening tests' shared helpers assert too; let pytest explain their failures as in a test.
pytest.register_assert_rewrite("hardening_helpers")


@pytest.fixture
def hide_module(monkeypatch):
    """hide_module(name): from then on in the test, importing `name` or one of its submodules raises
    ImportError("No module named 'name'"), as where the package is not installed."""
    real_import = builtins.__import__

    def hide(module: str) -> None:
        def importer(name, *args, **kwargs):
            if name == module or name.startswith(module + "."):
                raise ImportError(f"No module named '{module}'")
            return real_import(name, *args, **kwargs)

        monkeypatch.setattr(builtins, "__import__", importer)

    return hide
