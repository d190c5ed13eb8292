"""The renderer's tests run on a headless EGL context, in a pytest process of their own.

An EGL standalone context made before Qt's first GL widget makes that widget fail, so these
tests never share a process with the Qt tests. `pytest tests/render` runs them directly; when
one pytest run collects tests outside this folder too (the whole suite), the tests of this
folder are replaced by a single test, `tests/render::in their own process`, which runs them with
`python -m pytest` in a subprocess and passes or fails with them, showing their report.
"""

from __future__ import annotations

import gc
import os
import subprocess
import sys
from pathlib import Path

import pytest

RENDER_TESTS = Path(__file__).resolve().parent
REPO_ROOT = RENDER_TESTS.parents[1]
CHILD_MARKER = "AMD_RENDER_TESTS_CHILD"


def _in_this_folder(item: pytest.Item) -> bool:
    return RENDER_TESTS in Path(str(item.path)).resolve().parents


def pytest_collection_modifyitems(session: pytest.Session, config: pytest.Config, items: list) -> None:
    if os.environ.get(CHILD_MARKER):
        return
    ours = [item for item in items if _in_this_folder(item)]
    if not ours or len(ours) == len(items):
        return
    node_ids = [item.nodeid for item in ours]
    folder = ours[0].getparent(pytest.Dir) or session
    items[:] = [item for item in items if not _in_this_folder(item)]
    items.append(RenderTestsInOwnProcess.from_parent(folder, name="in their own process", node_ids=node_ids))


class RenderTestsFailed(Exception):
    pass


class RenderTestsInOwnProcess(pytest.Item):
    def __init__(self, *, node_ids: list[str], **kwargs):
        super().__init__(**kwargs)
        self.node_ids = node_ids

    def runtest(self) -> None:
        env = dict(os.environ, **{CHILD_MARKER: "1"})
        # The render tests need no X server: keep pytest-xvfb from starting one.
        command = [sys.executable, "-m", "pytest", "-q", "-p", "no:xvfb", "-p", "no:cacheprovider", *self.node_ids]
        result = subprocess.run(command, cwd=REPO_ROOT, env=env, capture_output=True, text=True)
        if result.returncode != 0:
            raise RenderTestsFailed(result.stdout[-12000:] + result.stderr[-4000:])

    def repr_failure(self, excinfo, style=None):
        if isinstance(excinfo.value, RenderTestsFailed):
            return f"the render tests failed in their own process:\n{excinfo.value}"
        return super().repr_failure(excinfo)

    def reportinfo(self):
        return RENDER_TESTS, None, self.name


@pytest.fixture(scope="session")
def gl_context():
    """One headless OpenGL 3.3 context for the session; objects dropped without `release()`
    are collected in `ctx.objects` (moderngl's context_gc mode) so tests can count leaks."""
    from amd_studio.render.headless import create_headless_context

    ctx = create_headless_context()
    ctx.gc_mode = "context_gc"
    yield ctx
    ctx.release()


@pytest.fixture
def gl_ctx(gl_context):
    """The session's context, made current for the test (another test may have made and
    dropped its own), and checked for GL errors and dropped objects after it."""
    with gl_context:
        gl_context.clear_errors()
        gl_context.objects.clear()
        yield gl_context
        error = gl_context.error
    assert error == "GL_NO_ERROR", f"the test left a GL error: {error}"
    gc.collect()
    leaked = [type(obj).__name__ for obj in gl_context.objects if "Invalid" not in type(obj).__name__]
    gl_context.objects.clear()
    assert not leaked, f"GL objects dropped without release(): {leaked}"
