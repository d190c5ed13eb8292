"""Which stretch of the timeline the timeline view shows: a scale and a scroll offset (Qt-free).

The scale is in pixels per frame. "Fit" (no scale of its own) shows the whole timeline and
keeps doing so as segments are added or the window is resized; a zoomed-in scale stays put
instead, so the blocks keep their size while the user edits. Positions are in pixels from
the left of the drawing area (the view's width less its margins).
"""

from __future__ import annotations

from amd_core.timeline import MIN_FRAMES

MAX_PIXELS_PER_FRAME = 16.0  # one second is 320 px: a 2 s block fills a small window
MIN_VIEW_WIDTH = 50.0
FOLLOW_LEAD = 0.1  # a playhead that runs out of view comes back this far from the left edge


class TimelineZoom:
    def __init__(self) -> None:
        self._scale: float | None = None  # None: fit the whole timeline
        self.scroll = 0.0  # pixels of the timeline left of the view
        self.view_width = 900.0
        self.total_frames = MIN_FRAMES

    # ----- what is shown
    def set_extent(self, view_width: float, total_frames: int) -> None:
        """The drawing area's width and the timeline's length (both change under the view)."""
        self.view_width = max(float(view_width), MIN_VIEW_WIDTH)
        self.total_frames = max(int(total_frames), MIN_FRAMES)
        self._clamp()

    @property
    def fit_scale(self) -> float:
        return self.view_width / self.total_frames

    @property
    def scale(self) -> float:
        """Pixels per frame: never less than fits the whole timeline."""
        if self._scale is None:
            return self.fit_scale
        return max(self._scale, self.fit_scale)

    @property
    def fitted(self) -> bool:
        return self.max_scroll <= 0.5

    @property
    def max_scroll(self) -> float:
        return max(self.total_frames * self.scale - self.view_width, 0.0)

    def x_of(self, frame: float) -> float:
        return frame * self.scale - self.scroll

    def frame_at(self, x: float) -> float:
        return (x + self.scroll) / self.scale

    def visible_frames(self) -> tuple[float, float]:
        return self.frame_at(0.0), self.frame_at(self.view_width)

    # ----- changes (each returns whether anything moved)
    def fit(self) -> bool:
        before = (self.scale, self.scroll)
        self._scale, self.scroll = None, 0.0
        return before != (self.scale, self.scroll)

    def zoom_at(self, x: float, factor: float) -> bool:
        """Scale by `factor` keeping the frame under `x` where it is."""
        before = (self.scale, self.scroll)
        frame = self.frame_at(x)
        self._set_scale(self.scale * factor)
        self.scroll = frame * self.scale - x
        self._clamp()
        return before != (self.scale, self.scroll)

    def show_frames(self, first: float, last: float, padding: float = 0.04) -> bool:
        """Fit frames first..last in the view with `padding` (a share of the width) either side;
        centred when the span is too short for the largest scale."""
        before = (self.scale, self.scroll)
        span = max(last - first, 1.0)
        usable = self.view_width * (1.0 - 2.0 * padding)
        self._set_scale(usable / span)
        self.scroll = (first + last) / 2.0 * self.scale - self.view_width / 2.0
        self._clamp()
        return before != (self.scale, self.scroll)

    def scroll_to(self, pixels: float) -> bool:
        before = self.scroll
        self.scroll = float(pixels)
        self._clamp()
        return before != self.scroll

    def scroll_by(self, pixels: float) -> bool:
        return self.scroll_to(self.scroll + pixels)

    def follow(self, frame: float) -> bool:
        """Bring `frame` into view when it is outside (a page turn, as a playhead runs on)."""
        low, high = self.visible_frames()
        if low <= frame <= high:
            return False
        return self.scroll_to(frame * self.scale - FOLLOW_LEAD * self.view_width)

    # ----- internals
    def _set_scale(self, scale: float) -> None:
        scale = min(scale, MAX_PIXELS_PER_FRAME)
        # zooming out as far as the whole timeline is "fit", which then follows its length
        self._scale = None if scale <= self.fit_scale * 1.0001 else scale

    def _clamp(self) -> None:
        self.scroll = min(max(self.scroll, 0.0), self.max_scroll)
