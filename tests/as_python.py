"""A compiled kernel's own source run as Python: numba reads `NUMBA_DISABLE_JIT` when it
is imported, so the check runs again in a Python of its own with the JIT off."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

already_python = pytest.mark.skipif(os.environ.get("NUMBA_DISABLE_JIT") == "1",
                                    reason="already as Python")
"""Skips a test that re-runs a check as Python when the whole suite runs so."""


def run_as_python(module: str, call: str) -> None:
    """`call` of the test module `module` (e.g. "check(20)"), with the JIT off."""
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    subprocess.run([sys.executable, "-c", f"import {module} as t; t.{call}"], env=env,
                   check=True, cwd=os.path.dirname(__file__))
