"""Shared fixtures: the repository's scenes and, where it was built, the CLI to compare with."""

import os
import pathlib
import shutil

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENES = ROOT / "assets" / "scenes"


@pytest.fixture
def scenes() -> pathlib.Path:
    return SCENES


def cli_binary() -> str | None:
    """The omnibot CLI: $OMNIBOT_BIN, target/{debug,release}/omnibot, or on PATH."""
    env = os.environ.get("OMNIBOT_BIN")
    if env:
        return env
    for profile in ("debug", "release"):
        p = ROOT / "target" / profile / "omnibot"
        if p.exists():
            return str(p)
    return shutil.which("omnibot")


@pytest.fixture
def cli() -> str:
    b = cli_binary()
    if b is None:
        pytest.skip("the omnibot CLI is not built (cargo build), and OMNIBOT_BIN is not set")
    return b


def same_column(a, b) -> bool:
    """Bit-for-bit equality of two telemetry columns (NaN equal to NaN; names as text)."""
    import numpy as np

    if a.dtype.kind in "USO" or b.dtype.kind in "USO":
        return np.array_equal(a, b)
    return np.array_equal(a, b, equal_nan=True)
