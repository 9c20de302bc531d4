"""The two dependency profiles: requirements.txt (``make test``) and Ubuntu 24.04's versions of
numpy, scipy, matplotlib and PyYAML (requirements-jazzy.txt, ``make test-jazzy``).

The suite runs in both; this file checks that the second profile pins what Ubuntu 24.04 (ROS 2
Jazzy's platform) ships and that the running interpreter has the profile it is said to have
(``$BAM_REQUIREMENTS``, set by ``make test-jazzy``; default requirements.txt).
"""

from __future__ import annotations

import importlib.util
import os
import re
from importlib.metadata import version
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
UBUNTU_2404 = {"numpy": "1.26.4", "scipy": "1.11.4", "matplotlib": "3.6.3", "pyyaml": "6.0.1"}
"""python3-numpy, python3-scipy, python3-matplotlib, python3-yaml in Ubuntu 24.04 (noble)."""
BUILT_FOR_NUMPY_1 = {"pin": "2.7.0"}
"""Test-only packages whose newest wheels need numpy 2: the profile takes the newest release
built for numpy 1 (pinocchio 2.7.0 is what the URDF checks run on beside apt's numpy)."""
NOT_ON_THE_LAB_PC = {"numba"}
"""Dropped from the jazzy profile ("-name" lines): apt Jazzy has no numba (the batch engine's
laws run interpreted there)."""


def pins(path: Path) -> dict[str, str]:
    """``name==version`` lines of a requirements file (lower-case names, extras dropped)."""
    found = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        m = re.match(r"^([A-Za-z0-9_.-]+)(\[[^\]]*\])?==([^\s;#]+)", line)
        if m:
            found[m.group(1).lower()] = m.group(3)
    return found


def test_jazzy_profile_pins_ubuntu_2404_versions():
    jazzy = pins(REPO / "requirements-jazzy.txt")
    assert jazzy == {**UBUNTU_2404, **BUILT_FOR_NUMPY_1}
    # The Makefile replaces these pins of requirements.txt; a name it lacks would be lost.
    assert set(jazzy) <= set(pins(REPO / "requirements.txt"))
    assert absent(REPO / "requirements-jazzy.txt") == NOT_ON_THE_LAB_PC


def absent(path: Path) -> set[str]:
    """The ``-name`` lines of a profile: packages it drops from requirements.txt."""
    lines = path.read_text(encoding="utf-8").splitlines()
    return {line[1:].strip().lower() for line in lines if re.match(r"^-[A-Za-z]", line)}


def test_the_lab_pc_profile_has_no_compiler_and_the_engine_says_so():
    profile = REPO / os.environ.get("BAM_REQUIREMENTS", "requirements.txt")
    from bam_control.kernel import engine

    for name in absent(profile):
        assert importlib.util.find_spec(name) is None, f"{name} is installed in {profile.name}"
    # the lab PC's profile runs the laws interpreted; the bench's compiles them
    assert engine() == ("python" if "numba" in absent(profile) else "numba")


def test_the_running_profile_is_installed():
    profile = REPO / os.environ.get("BAM_REQUIREMENTS", "requirements.txt")
    wanted = pins(profile)
    for name in UBUNTU_2404:
        assert version(name) == wanted[name], f"{name}: {profile.name} pins {wanted[name]}"
