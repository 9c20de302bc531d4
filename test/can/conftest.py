"""Fixtures of the CAN tests (the rig itself: can_rig.py)."""

from __future__ import annotations

from typing import Any

import pytest
import yaml
from can_rig import CAN_MAP


@pytest.fixture
def doc() -> dict[str, Any]:
    """The shipped CAN map as its YAML document (a fresh copy for each test to change)."""
    return yaml.safe_load(CAN_MAP.read_text())
