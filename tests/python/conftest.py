"""pytest set-up shared by the Python tests."""

import pytest

# The hardening tests' shared helpers assert too; let pytest explain their failures as in a test.
pytest.register_assert_rewrite("hardening_helpers")
