"""Real mouse and keyboard input through the X server (the XTEST extension Xvfb has).

QTest hands events to a widget or window directly; these go through the X server, as a
user's clicks and keys do, so the platform decides which window gets them and which window
takes the focus. Needs libXtst (Debian: libxtst6, which scripts/setup_env.sh installs).
"""

from __future__ import annotations

import ctypes
import os

import pytest

# X keysyms (X11/keysymdef.h)
CONTROL = 0xFFE3
ALT = 0xFFE9
BACKSPACE = 0xFF08
LETTER_O = 0x006F
DIGIT_1 = 0x0031


class XInput:
    def __init__(self):
        if not os.environ.get("DISPLAY"):
            pytest.fail("real input needs the X server the suite runs under (pytest-xvfb)")
        try:
            self._x11 = ctypes.CDLL("libX11.so.6")
            self._xtest = ctypes.CDLL("libXtst.so.6")
        except OSError as error:
            pytest.fail(f"{error}: install libxtst6 (scripts/setup_env.sh does)")
        self._x11.XOpenDisplay.restype = ctypes.c_void_p
        self._x11.XOpenDisplay.argtypes = [ctypes.c_char_p]
        for function in (self._x11.XFlush, self._x11.XCloseDisplay):
            function.argtypes = [ctypes.c_void_p]
        self._x11.XKeysymToKeycode.argtypes = [ctypes.c_void_p, ctypes.c_ulong]
        self._x11.XKeysymToKeycode.restype = ctypes.c_ubyte
        self._xtest.XTestFakeMotionEvent.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_int, ctypes.c_int,
                                                     ctypes.c_ulong]
        for function in (self._xtest.XTestFakeButtonEvent, self._xtest.XTestFakeKeyEvent):
            function.argtypes = [ctypes.c_void_p, ctypes.c_uint, ctypes.c_int, ctypes.c_ulong]
        self._display = self._x11.XOpenDisplay(None)
        if not self._display:
            pytest.fail("could not open the X display for real input")

    def click(self, x: int, y: int, holding: tuple[int, ...] = ()) -> None:
        """A left click at screen pixel (x, y), with the keys `holding` held down."""
        self._xtest.XTestFakeMotionEvent(self._display, -1, int(x), int(y), 0)
        self._with_keys(holding, lambda: (self._xtest.XTestFakeButtonEvent(self._display, 1, True, 0),
                                          self._xtest.XTestFakeButtonEvent(self._display, 1, False, 0)))

    def drag(self, start: tuple[int, int], end: tuple[int, int], steps: int = 4) -> None:
        """The left button held from screen pixel `start` to `end`."""
        self._xtest.XTestFakeMotionEvent(self._display, -1, int(start[0]), int(start[1]), 0)
        self._xtest.XTestFakeButtonEvent(self._display, 1, True, 0)
        for step in range(1, steps + 1):
            x = start[0] + (end[0] - start[0]) * step / steps
            y = start[1] + (end[1] - start[1]) * step / steps
            self._xtest.XTestFakeMotionEvent(self._display, -1, int(x), int(y), 10)
        self._xtest.XTestFakeButtonEvent(self._display, 1, False, 10)
        self._x11.XFlush(self._display)

    def wheel_up(self, x: int, y: int) -> None:
        """One notch of the wheel away from the user, over screen pixel (x, y)."""
        self._xtest.XTestFakeMotionEvent(self._display, -1, int(x), int(y), 0)
        self._xtest.XTestFakeButtonEvent(self._display, 4, True, 0)  # X reports wheel turns as button 4
        self._xtest.XTestFakeButtonEvent(self._display, 4, False, 0)
        self._x11.XFlush(self._display)

    def key(self, keysym: int, holding: tuple[int, ...] = ()) -> None:
        """A key pressed and let go, with the keys `holding` held down."""
        code = self._code(keysym)
        self._with_keys(holding, lambda: (self._xtest.XTestFakeKeyEvent(self._display, code, True, 0),
                                          self._xtest.XTestFakeKeyEvent(self._display, code, False, 0)))

    def _with_keys(self, holding, action) -> None:
        codes = [self._code(keysym) for keysym in holding]
        for code in codes:
            self._xtest.XTestFakeKeyEvent(self._display, code, True, 0)
        action()
        for code in reversed(codes):
            self._xtest.XTestFakeKeyEvent(self._display, code, False, 0)
        self._x11.XFlush(self._display)

    def _code(self, keysym: int) -> int:
        code = self._x11.XKeysymToKeycode(self._display, keysym)
        if not code:
            pytest.fail(f"the X server has no key for keysym {keysym:#x}")
        return code

    def close(self) -> None:
        if self._display:
            self._x11.XCloseDisplay(self._display)
            self._display = None


@pytest.fixture
def x_input():
    sender = XInput()
    yield sender
    sender.close()
