"""One spec per node: docs/CONFIG.md is generated from the specs, every config file equals its
spec key by key, no file restates a value another file holds, and every spec field is
complete."""

from __future__ import annotations

import dataclasses
import shutil
import typing
from pathlib import Path

import pytest

from bam_bringup.config_lint import file_rows, yaml_mismatches
from bam_bringup.config_reference import run
from bam_bringup.config_registry import FILES, NODE_PARAMETERS
from bam_bringup.config_render import render
from bam_msgs_py.config import config_dir
from bam_msgs_py.param_spec import FieldSpec, SpecError, field_specs

DOC = Path(__file__).resolve().parents[2] / "docs" / "CONFIG.md"


def _all_spec_classes() -> list[type]:
    """Every settings dataclass of the config files and nodes, nested ones included."""
    seen: list[type] = []
    todo = [c for cf in FILES for s in cf.sections for c in s.specs]
    todo += [c for classes in NODE_PARAMETERS.values() for c in classes]
    while todo:
        cls = todo.pop(0)
        if cls in seen:
            continue
        seen.append(cls)
        hints = typing.get_type_hints(cls)
        todo += [
            hints[f.name]
            for f in dataclasses.fields(cls)
            if dataclasses.is_dataclass(hints[f.name])
        ]
    return seen


SPEC_CLASSES = _all_spec_classes()


def test_config_reference_is_current():
    assert DOC.read_text(encoding="utf-8") == render(), (
        "docs/CONFIG.md is stale: run .venv/bin/bam config-doc --out docs/CONFIG.md"
    )


def test_check_option_detects_a_stale_file(tmp_path):
    import argparse

    stale = tmp_path / "CONFIG.md"
    stale.write_text(render().replace("compensation gain", "gain"), encoding="utf-8")
    assert run(argparse.Namespace(check=stale, out=None)) == 1
    assert run(argparse.Namespace(check=None, out=stale)) == 0
    assert run(argparse.Namespace(check=stale, out=None)) == 0


def test_every_config_file_equals_its_specs():
    assert yaml_mismatches() == []


def test_mismatches_are_found(tmp_path):
    folder = tmp_path / "config"
    shutil.copytree(config_dir(), folder)
    ctrl = folder / "controller.yaml"
    text = ctrl.read_text(encoding="utf-8")
    ctrl.write_text(
        text.replace("kc: 0.704", "kc: 0.7")
        .replace("    delta: 3.0", "    delta: 3")
        .replace("    gravity_mps2: 9.81", "    gravity_mps: 9.81"),
        encoding="utf-8",
    )
    drv = folder / "driver.yaml"
    drv.write_text(
        "\n".join(
            line
            for line in drv.read_text(encoding="utf-8").splitlines()
            if "lockstep_max_speed" not in line
        )
        + "\n",
        encoding="utf-8",
    )
    problems = yaml_mismatches(folder)
    assert any("bam_controller.kc: 0.7 in the file, 0.704 in the spec" in p for p in problems)
    assert any("bam_controller.delta: 3 in the file" in p for p in problems)  # int, not 3.0
    assert any("bam_controller.gravity_mps: no spec has this key" in p for p in problems)
    assert any("bam_controller.gravity_mps2: missing" in p for p in problems)
    assert any("bam_driver.lockstep_max_speed: missing" in p for p in problems)
    assert len(problems) == 5, problems


def test_a_value_of_another_file_is_not_restated(tmp_path):
    """The device's values and the guard's live in their own files: a controller.yaml or
    driver.yaml that states one again is refused, and so is a device description the spec
    defaults do not follow (a default no longer read from it)."""
    folder = tmp_path / "config"
    shutil.copytree(config_dir(), folder)
    ctrl = folder / "controller.yaml"
    ctrl.write_text(
        ctrl.read_text(encoding="utf-8").replace(
            "    kc: 0.704", "    fc_hat_n: 15.81\n    kc: 0.704"
        ),
        encoding="utf-8",
    )
    drv = folder / "driver.yaml"
    drv.write_text(
        drv.read_text(encoding="utf-8").replace(
            "    rate_hz:", "    guard:\n      kc_max: 0.704\n    rate_hz:"
        ),
        encoding="utf-8",
    )
    dev = folder / "device.yaml"
    dev.write_text(
        dev.read_text(encoding="utf-8").replace("km_m: 0.002125", "km_m: 0.0025"),
        encoding="utf-8",
    )
    problems = yaml_mismatches(folder)
    assert any(
        "bam_controller.fc_hat_n: stated here, but its one source is device.yaml:fc_hat_n" in p
        for p in problems
    ), problems
    assert any(
        "bam_driver.guard.kc_max: stated here, but its one source is guard.yaml" in p
        for p in problems
    ), problems
    assert any(
        "bam_controller.km_m: spec default 0.002125, but device.yaml:km_m is 0.0025" in p
        for p in problems
    ), problems
    assert len(problems) == 3, problems


def test_a_broken_device_description_is_a_mismatch(tmp_path):
    folder = tmp_path / "config"
    shutil.copytree(config_dir(), folder)
    dev = folder / "device.yaml"
    dev.write_text(
        dev.read_text(encoding="utf-8").replace("sigma2_n2:", "sigma_n2:"), encoding="utf-8"
    )
    [problem] = yaml_mismatches(folder)
    assert "unknown key(s) sigma_n2" in problem and "missing key(s) sigma2_n2" in problem


def test_every_config_key_has_a_comment():
    for cf in FILES:
        rows = file_rows(config_dir() / cf.name)
        assert rows, cf.name
        undocumented = [k for k, _v, d in rows if not d]
        assert not undocumented, f"{cf.name}: keys without a comment: {undocumented}"


def test_parser_reads_nesting_and_comments(tmp_path):
    f = tmp_path / "x.yaml"
    f.write_text(
        "node:\n  ros__parameters:\n    # the gain\n    k: [1, 2]  # N\n"
        "    sub:\n      a: 'x # y'  # quoted hash\n"
    )
    assert file_rows(f) == [
        ("node.k", "[1, 2]", "the gain N"),
        ("node.sub.a", "'x # y'", "quoted hash"),
    ]


@pytest.mark.parametrize("cls", SPEC_CLASSES, ids=lambda c: c.__name__)
def test_every_field_is_specified(cls):
    """Each field has a description, and each numeric one a range (published by the nodes)."""
    for f in field_specs(cls):
        assert f.description, f"{cls.__name__}.{f.name}: no description"
        if f.numeric:
            assert f.has_range, f"{cls.__name__}.{f.name}: numeric without a range"


def _outside(f: FieldSpec, i: int) -> list[tuple[float, str]]:
    """Values just outside element ``i``'s range (and its open ends), with the bound text."""
    b = f.bound_of(i)
    assert b is not None
    width = max(b.hi - b.lo, 1.0)
    values = [b.lo - width, b.hi + width] if f.element is float else [b.lo - 1, b.hi + 1]
    values += [v for v, is_open in ((b.lo, b.lo_open), (b.hi, b.hi_open)) if is_open]
    return [(int(v) if f.element is int else float(v), b.text) for v in values]


@pytest.mark.parametrize("cls", SPEC_CLASSES, ids=lambda c: c.__name__)
def test_the_spec_validates_construction(cls):
    """Every bound is enforced at construction (check_fields in __post_init__), refused with
    the field, the element and the bound; the defaults pass."""
    default = cls()
    for f in field_specs(cls):
        if len(f.path) != 1 or not f.has_range:
            continue  # nested fields: their own class is in the list
        n = f.length if f.is_array else 1
        for i in range(n or 0):
            where = f"{f.name}[{i}]" if f.is_array else f.name
            for value, text in _outside(f, i):
                new = value
                if f.is_array:
                    new = list(getattr(default, f.name))
                    new[i] = value
                with pytest.raises(SpecError) as err:
                    dataclasses.replace(default, **{f.name: new})
                assert str(err.value) == f"{where}: must be in {text}, got {value!r}"
            b = f.bound_of(i)
            for end, is_open in ((b.lo, b.lo_open), (b.hi, b.hi_open)):
                if not is_open:  # a closed end passes the field's own check
                    value = int(end) if f.element is int else float(end)
                    if f.is_array:
                        value = [*f.default[:i], value, *f.default[i + 1 :]]
                    f.check(value)
