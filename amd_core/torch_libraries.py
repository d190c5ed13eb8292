"""Loading torch's shared libraries without holding Python's interpreter lock.

`import torch` maps about a gigabyte of shared libraries (libtorch and, in CUDA builds, the
CUDA libraries it links) through `ctypes.CDLL` and the extension-module loader, both of which
hold the interpreter lock for the whole `dlopen`: a program importing torch on a side thread
(the studio, whose window is up meanwhile) stops every other Python thread for 0.3-0.6 s.
Called through ctypes as a foreign function, `dlopen` runs with the lock released; once the
libraries are in the process, torch's own loads of them are only reference counts.
"""

from __future__ import annotations

import ctypes
import importlib.util
import os
import sys
from pathlib import Path

# libtorch_python pulls in libtorch, libtorch_cpu, libc10 and (CUDA builds) the CUDA libraries.
LIBRARIES = ("libtorch_global_deps.so", "libtorch_python.so")


def preload_torch_libraries() -> bool:
    """Map torch's shared libraries into the process with the interpreter lock released.

    Returns whether they were loaded; where they cannot be (another platform, another layout
    of the torch package), nothing happens and `import torch` simply loads them itself.
    """
    if not sys.platform.startswith("linux") or "torch" in sys.modules:
        return False
    spec = importlib.util.find_spec("torch")  # finds the package without importing it
    if spec is None or not spec.submodule_search_locations:
        return False
    folder = Path(list(spec.submodule_search_locations)[0]) / "lib"
    libc = ctypes.CDLL(None)  # a CDLL's functions run with the interpreter lock released
    dlopen = libc.dlopen
    dlopen.restype = ctypes.c_void_p
    dlopen.argtypes = [ctypes.c_char_p, ctypes.c_int]
    paths = [folder / name for name in LIBRARIES if (folder / name).is_file()]
    handles = [dlopen(os.fsencode(path), os.RTLD_NOW | os.RTLD_GLOBAL) for path in paths]
    return bool(paths) and all(handles)
