"""Trial marks: a study's trial boundaries and conditions, as the bag itself carries them (no ROS).

A study runner (``bam study``) publishes one :class:`TrialMark` when a trial starts and one when
it ends (or is aborted) on :data:`bam_msgs_py.names.Topics.STUDY_TRIAL`, a standard
``diagnostic_msgs/DiagnosticArray``: one status named :data:`STATUS_NAME` whose key/value pairs
are the mark's fields (:meth:`TrialMark.to_values`; mappings as JSON text), and the header stamp
the device time of the event. The recorder records the topic like any other, so ``ros2 bag
info``, ``ros2 topic echo`` and any MCAP reader show the marks without knowing bam; the bag
analysis reads them back with :meth:`TrialMark.from_values` and segments the session by trial.

The device time of a trial: ``start_ns`` is the stamp of its first sample (the runner schedules
the controller's mode change and VE for it), ``end_ns`` of its last; the analysed window of a
trial is ``[start_ns + settle_s, end_ns]``.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields
from typing import Any, Final, Literal

__all__ = ["EVENTS", "STATUS_NAME", "TrialMark"]

STATUS_NAME: Final[str] = "bam_study: trial"
"""The name of the one status a mark's DiagnosticArray carries."""

EVENTS: Final[tuple[str, ...]] = ("start", "end", "abort")
"""``start``: the trial begins (its first sample); ``end``: it ran its duration; ``abort``: it was
interrupted (Ctrl-C, a node that died): its samples are in the bag, marked incomplete."""

_MAPPINGS = ("ve_params", "controller", "trajectory")
_INTS = ("index", "of", "repetition", "start_ns", "end_ns")
_FLOATS = ("settle_s", "duration_s")


@dataclass(frozen=True)
class TrialMark:
    """One trial event. ``index`` is the trial's place in the order run (0-based, of ``of``),
    ``condition`` its condition's name (the same for every repetition), ``repetition`` which
    one (0-based). ``ve_kind`` is ``None`` for no VE (free motion). Times in ns of device time,
    durations in s."""

    event: Literal["start", "end", "abort"]
    study: str
    session: str
    index: int
    of: int
    condition: str
    repetition: int
    axis: str
    control: str
    ve_kind: str | None
    settle_s: float
    duration_s: float
    start_ns: int
    end_ns: int = -1
    """-1 on a ``start`` mark (the end is not known yet)."""
    ve_params: Mapping[str, Any] = field(default_factory=dict)
    controller: Mapping[str, Any] = field(default_factory=dict)
    """Controller parameter overrides of this trial (besides ``mode``)."""
    trajectory: Mapping[str, Any] = field(default_factory=dict)
    """The task node's trajectory parameters of this trial."""

    def __post_init__(self) -> None:
        if self.event not in EVENTS:
            raise ValueError(f"event must be one of {', '.join(EVENTS)}, got {self.event!r}")
        if not 0 <= self.index < self.of:
            raise ValueError(f"index {self.index} outside 0..{self.of - 1}")

    @property
    def stamp_ns(self) -> int:
        """The device time the mark is about: the start, or the end of an ended trial."""
        return self.start_ns if self.event == "start" else self.end_ns

    def to_values(self) -> dict[str, str]:
        """The status' key/value pairs (strings; mappings as JSON, no VE as an empty string)."""
        out: dict[str, str] = {}
        for k, v in asdict(self).items():
            if k in _MAPPINGS:
                out[k] = json.dumps(v, sort_keys=True, default=str)
            elif v is None:
                out[k] = ""
            else:
                out[k] = str(v)
        return out

    @classmethod
    def from_values(cls, values: Mapping[str, str]) -> TrialMark:
        """The mark of a status' key/value pairs; ValueError naming the key when one is
        missing or malformed."""
        kwargs: dict[str, Any] = {}
        for f in fields(cls):
            if f.name not in values:
                if f.name in ("end_ns", *_MAPPINGS):
                    continue
                raise ValueError(f"trial mark: no {f.name!r}")
            raw = values[f.name]
            try:
                if f.name in _MAPPINGS:
                    kwargs[f.name] = json.loads(raw) if raw else {}
                elif f.name in _INTS:
                    kwargs[f.name] = int(raw)
                elif f.name in _FLOATS:
                    kwargs[f.name] = float(raw)
                elif f.name == "ve_kind":
                    kwargs[f.name] = raw or None
                else:
                    kwargs[f.name] = raw
            except ValueError as exc:
                raise ValueError(f"trial mark: {f.name} {raw!r}: {exc}") from exc
        return cls(**kwargs)
