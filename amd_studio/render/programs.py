"""GLSL programs read from the package's `amd_studio/render/shaders/` folder, cached per renderer.

The cache belongs to one `ProgramLibrary`, which belongs to one renderer on one context:
programs are never shared between contexts (a Qt widget's and a headless one may live in the
same process), and `release()` frees them all.
"""

from __future__ import annotations

from pathlib import Path

import moderngl
import numpy as np

from amd_core.errors import AmdError


class ShaderError(AmdError):
    """A GLSL file is missing or does not compile on this OpenGL driver."""


def default_shader_dir() -> Path:
    """The `shaders/` folder of this package (package data: it travels in the wheel)."""
    from importlib.resources import files

    return Path(str(files("amd_studio.render").joinpath("shaders")))


class ProgramLibrary:
    """Compiles `<vertex>.vert` + `<fragment>.frag` on first use, keeps them until `release()`."""

    def __init__(self, ctx: moderngl.Context, shader_dir: Path | str | None = None):
        self._ctx = ctx
        self._dir = Path(shader_dir) if shader_dir is not None else default_shader_dir()
        if not self._dir.is_dir():
            raise ShaderError(
                f"shader folder {self._dir} does not exist: reinstall AMD Studio (its "
                "shaders ship in amd_studio/render/shaders) or pass a folder as shader_dir"
            )
        self._programs: dict[tuple[str, str], moderngl.Program] = {}

    def get(self, vertex: str, fragment: str | None = None) -> moderngl.Program:
        """The program of `vertex`.vert and `fragment`.frag (the same name when omitted)."""
        key = (vertex, fragment or vertex)
        program = self._programs.get(key)
        if program is None:
            program = self._compile(*key)
            self._programs[key] = program
        return program

    def release(self) -> None:
        for program in self._programs.values():
            program.release()
        self._programs.clear()

    def _compile(self, vertex: str, fragment: str) -> moderngl.Program:
        paths = (self._dir / f"{vertex}.vert", self._dir / f"{fragment}.frag")
        for path in paths:
            if not path.is_file():
                raise ShaderError(f"{path} is missing: reinstall AMD Studio (its shaders ship in amd_studio/render/shaders)")
        sources = [path.read_text(encoding="utf-8") for path in paths]
        try:
            return self._ctx.program(vertex_shader=sources[0], fragment_shader=sources[1])
        except moderngl.Error as error:
            raise ShaderError(
                f"GLSL program {paths[0].name} + {paths[1].name} in {self._dir} failed to build: "
                f"{error}"
            ) from error


def set_uniform(program: moderngl.Program, name: str, value) -> None:
    """Set a uniform if the driver kept it (GLSL compilers drop the ones a shader ignores)."""
    uniform = program.get(name, None)
    if uniform is None:
        return
    if isinstance(value, np.ndarray):
        uniform.write(np.ascontiguousarray(value, dtype=np.float32).tobytes())
    else:
        uniform.value = value


def write_matrix(program: moderngl.Program, name: str, matrix: np.ndarray) -> None:
    """Upload a row-major numpy 4x4 as the column-major mat4 GLSL expects."""
    set_uniform(program, name, np.asarray(matrix, dtype=np.float32).T)
