"""Episode videos: frames to an MP4 (H.264 through imageio and its ffmpeg), or to a GIF
(Pillow) where ffmpeg is missing, written atomically (a temporary file beside the target,
renamed when complete).

Frames come from ``TargetTrackingEnv.render()`` (rgb_array mode), live in ``attn simulate
video=K`` or replayed from an evaluation's stored traces (:mod:`attn_cli.evaluation.replay`),
so every video is drawn by the one renderer.
"""

from __future__ import annotations

import functools
import os
import tempfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from attn_cli.config import check_int
from attn_cli.io import _umask

VIDEO_FPS = 10  # frames per second of a video: 5 steps a second, 2.5x real time (tau 0.5 s)
VIDEO_HELP = "the number of episodes to record from the first; 0: none"


def check_video(value: Any) -> int:
    """``video=`` as an int >= 0, else a ValueError naming the key, the value and what is
    allowed."""
    try:
        return check_int("video", value, minimum=0)
    except ValueError as e:
        raise ValueError(f"{e} ({VIDEO_HELP})") from None


@functools.cache
def have_ffmpeg() -> bool:
    """Whether imageio can reach an ffmpeg executable (imageio-ffmpeg's, or IMAGEIO_FFMPEG_EXE)."""
    try:
        import imageio_ffmpeg

        imageio_ffmpeg.get_ffmpeg_exe()
    except Exception:  # noqa: BLE001 - any failure means: no ffmpeg, fall back to GIF
        return False
    return True


def video_suffix() -> str:
    """``.mp4`` where ffmpeg is available, else ``.gif``."""
    return ".mp4" if have_ffmpeg() else ".gif"


class VideoWriter:
    """Append frames, then ``close()`` (or leave the ``with`` block) to put the file in place;
    on an error the temporary file is removed and nothing is left at ``path``.

    ``path``'s suffix picks the format (.mp4 or .gif); :func:`video_suffix` says which one
    this machine can write.
    """

    def __init__(self, path: str | Path, fps: float = VIDEO_FPS):
        import imageio.v2 as iio

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        suffix = self.path.suffix.lower()
        if suffix not in (".mp4", ".gif"):
            raise ValueError(f"video {str(self.path)!r}: the file must end in .mp4 or .gif")
        fd, tmp = tempfile.mkstemp(
            dir=self.path.parent, prefix=f".{self.path.name}.", suffix=suffix
        )
        os.close(fd)
        self._tmp = Path(tmp)
        self.frames = 0
        if suffix == ".mp4":
            self._writer = iio.get_writer(
                self._tmp,
                format="FFMPEG",
                mode="I",
                fps=fps,
                codec="libx264",
                pixelformat="yuv420p",  # what browsers and players decode
                quality=None,
                macro_block_size=16,
                ffmpeg_log_level="error",
                output_params=["-crf", "23", "-preset", "veryfast", "-movflags", "+faststart"],
            )
        else:
            self._writer = iio.get_writer(
                self._tmp, format="GIF", mode="I", duration=1000.0 / fps, loop=0
            )

    def append(self, frame: np.ndarray) -> None:
        self._writer.append_data(np.asarray(frame, dtype=np.uint8))
        self.frames += 1

    def close(self) -> Path:
        self._writer.close()
        os.chmod(self._tmp, 0o666 & ~_umask())  # mkstemp makes 0600; results are shared files
        os.replace(self._tmp, self.path)
        return self.path

    def abort(self) -> None:
        try:
            self._writer.close()
        except Exception:  # noqa: BLE001 - the file is dropped anyway
            pass
        self._tmp.unlink(missing_ok=True)

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def write_video(path: str | Path, frames: Iterable[np.ndarray], fps: float = VIDEO_FPS) -> Path:
    """Write ``frames`` to ``path`` (.mp4 or .gif) atomically; returns the path."""
    with VideoWriter(path, fps) as w:
        for f in frames:
            w.append(f)
    return Path(path)


def read_frames(path: str | Path) -> np.ndarray:
    """The decoded frames of a video, (n, H, W, 3) uint8."""
    import imageio.v2 as iio

    path = Path(path)
    if path.suffix.lower() == ".gif":
        frames = iio.mimread(path, memtest=False)
    else:
        reader = iio.get_reader(path, format="FFMPEG")
        try:
            frames = list(reader.iter_data())
        finally:
            reader.close()
    return np.stack([np.asarray(f)[..., :3] for f in frames])
