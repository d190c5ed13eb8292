"""The studio's fixtures live in studio_fixtures.py, shared with tests/e2e."""

from studio_fixtures import *  # noqa: F401,F403
