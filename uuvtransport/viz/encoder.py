"""The H.264 MP4 encoder of the viewers' videos (the ffmpeg inside imageio-ffmpeg)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from uuvtransport.io import safe

__all__ = ["Encoder"]


class Encoder:
    """H.264 MP4 through the ffmpeg that ships inside imageio-ffmpeg; written to a temporary, then renamed."""

    def __init__(self, out: Path, width: int, height: int, fps: float) -> None:
        import imageio_ffmpeg

        self.out = out
        # ffmpeg opens a path: it gets one in a new private folder beside OUT (io.safe), renamed out
        # over OUT when whole, so no half file is left and nothing is written through a planted link
        self._pending = safe.private_path(out)
        self.tmp = self._pending.path
        try:
            self._gen = imageio_ffmpeg.write_frames(
                str(self.tmp),
                (width, height),
                fps=fps,
                codec="libx264",
                pix_fmt_out="yuv420p",
                quality=None,
                macro_block_size=1,
                ffmpeg_log_level="error",
                # -f mp4: the muxer, whatever OUT's name ends in
                output_params=["-preset", "veryfast", "-crf", "23", "-movflags", "+faststart", "-f", "mp4"],
            )
            self._gen.send(None)
        except BaseException:
            self._pending.discard()
            raise
        self.frames = 0

    def write(self, rgb: np.ndarray) -> None:
        self._gen.send(np.ascontiguousarray(rgb))
        self.frames += 1

    def close(self, keep: bool = True) -> None:
        try:
            self._gen.close()
        except BaseException:
            self._pending.discard()
            raise
        if keep and self.frames:
            self._pending.commit()
        else:
            self._pending.discard()
