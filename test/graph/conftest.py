"""Node tests: every node runs as a real process (loopback only, the session's domain)."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
