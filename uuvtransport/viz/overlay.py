"""Text and a tension colour bar composited onto rendered frames (PIL, which matplotlib already needs).

Drawn on the numpy image after MuJoCo renders it, so the same code serves the log renderer and the
live video writer, and a frame's 3-D content never depends on the overlay.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from uuvtransport.viz.style import TENSION_RAMP, TENSION_STOPS

__all__ = ["EVENT_SHOW_S", "Overlay", "latest_event", "notable_event"]

EVENT_SHOW_S = 4.0  # s: how long an event's text stays on screen after it happened
_BOX = (0, 0, 0, 150)  # translucent backing behind text, RGBA
_TEXT = (255, 255, 255, 255)
_WARN = (255, 200, 80, 255)
_ERROR = (255, 110, 100, 255)


def notable_event(level: str, message: str) -> bool:
    """A scenario event ('event ...' lines) or an error (a cable breaking, a contact), not the run's
    start or end nor the routine slack/taut lines: what figures mark and videos keep on screen."""
    if message.startswith("event "):
        return True
    return level == "error" and not message.startswith(("run started", "run ended"))


def latest_event(
    events: Sequence[tuple[float, str, str]], t: float, show_s: float = EVENT_SHOW_S
) -> tuple[float, str, str] | None:
    """The event to show at time t, s: of the (time s, level, message) with time ≤ t < time + show_s,
    the latest notable one (`notable_event`) if any, else the latest; None if there is none."""
    recent = [ev for ev in events if ev[0] <= t + 1e-9 and t - ev[0] < show_s]
    notable = [ev for ev in recent if notable_event(ev[1], ev[2])]
    pick = notable or recent
    return pick[-1] if pick else None


class Overlay:
    """Draws the simulated time, a tension colour bar, the latest event and the final status.

    Layout (fractions of the image): time top-left; the colour bar (0 N to `tension_scale` N, the
    ramp of `style.tension_colors`) at the right edge; the event line bottom-left; the status as a
    banner at the bottom centre, above the event line.

    Args:
        width, height: image size, pixels.
        tension_scale: the tension at the top of the ramp, N.
        title: a short label drawn after the time (the scenario's name), or "".
        top_reserved: pixels at the top right kept clear (the overview's inset); the bar goes below.
    """

    def __init__(
        self, width: int, height: int, tension_scale: float, title: str = "", top_reserved: int = 0
    ) -> None:
        self.w, self.h = width, height
        self.scale = float(tension_scale)
        self.title = title
        self.fs = max(9, round(height / 30))
        self.font = ImageFont.load_default(size=self.fs)
        self.small = ImageFont.load_default(size=max(8, round(self.fs * 0.8)))
        self.bar = self._colour_bar()
        m = max(4, self.fs // 2)
        y = max((height - self.bar.height) // 2, top_reserved + m)
        self.bar_xy = (width - self.bar.width - m, max(0, min(y, height - self.bar.height - m)))

    def _colour_bar(self) -> Image.Image:
        """The colour bar with its labels, as an RGBA patch (ramp top = scale N)."""
        bh = max(24, int(self.h * 0.42))
        bw = max(6, int(self.w / 70))
        x = np.linspace(1.0, 0.0, bh)
        rgb = np.stack([np.interp(x, TENSION_STOPS, TENSION_RAMP[:, c]) for c in range(3)], axis=-1)
        ramp = np.repeat(rgb[:, None, :], bw, axis=1).astype(np.uint8)
        labels = [f"{self.scale:.0f}", f"{self.scale / 2:.0f}", "0"]
        lw = max(int(self.small.getlength(s)) for s in [*labels, "N"])
        pad = 3
        head = self.fs + 2 * pad
        W, H = bw + lw + 4 * pad, bh + head + pad + self.fs // 2
        img = Image.new("RGBA", (W, H), _BOX)
        img.paste(Image.fromarray(ramp, "RGB"), (pad, head))
        d = ImageDraw.Draw(img)
        d.text((pad, pad), "T (N)", font=self.small, fill=_TEXT)
        for k, s in enumerate(labels):
            y = head + round(k * (bh - 1) / 2)
            d.line([(pad + bw, y), (pad + bw + 3, y)], fill=_TEXT)
            d.text((pad + bw + 5, y), s, font=self.small, fill=_TEXT, anchor="lm")
        return img

    def _text(self, d: ImageDraw.ImageDraw, xy: tuple[int, int], s: str, fill: tuple[int, ...]) -> None:
        x0, y0, x1, y1 = d.textbbox(xy, s, font=self.font)
        d.rectangle((x0 - 4, y0 - 3, x1 + 4, y1 + 3), fill=_BOX)
        d.text(xy, s, font=self.font, fill=fill)

    def apply(
        self,
        rgb: np.ndarray,
        t: float,
        event: tuple[float, str, str] | None = None,
        status: str | None = None,
    ) -> np.ndarray:
        """A copy of the (H, W, 3) uint8 frame with the overlays drawn on it.

        Args:
            rgb: the rendered frame. t: simulated time, s.
            event: (time s, level, message) to show, or None.
            status: the run's outcome to show as a banner (the final frames), or None.
        """
        img = Image.fromarray(np.ascontiguousarray(rgb), "RGB")
        img.paste(self.bar, self.bar_xy, self.bar)
        d = ImageDraw.Draw(img, "RGBA")
        m = max(4, self.fs // 2)
        head = f"t = {t:6.1f} s" + (f"   {self.title}" if self.title else "")
        self._text(d, (m, m), head, _TEXT)
        if event is not None:
            when, level, msg = event
            colour = {"warning": _WARN, "error": _ERROR}.get(level, _TEXT)
            self._text(d, (m, self.h - m - self.fs - 2), f"{when:.1f} s  {msg}", colour)
        if status:
            tw = int(d.textlength(status, font=self.font))
            # bottom centre, above the event line: the scene's middle stays visible
            xy = ((self.w - tw) // 2, self.h - m - 2 * (self.fs + 8))
            self._text(d, xy, status, _TEXT)
        return np.asarray(img)
