"""End-to-end flows use the studio fixtures of tests/ui."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "ui"))

from studio_fixtures import *  # noqa: E402,F401,F403
