"""A recorded run as a video: the map beside its coverage-over-time panel, every K-th step.

Each frame shows the roads, the observers with their sensor disks and a
heading line to their destination, the targets coloured observed /
unobserved, and beside the map the observed fraction count_t / M and the
running rho up to the step shown. The figure is drawn once; each frame only
redraws what moves (blitting on matplotlib's Agg canvas). MP4 is written by
imageio-ffmpeg's bundled ffmpeg (H.264, extra ``[video]``), GIF by Pillow.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from ctograph.atomic import atomic_path
from ctograph.constraints import ConfigError
from ctograph.result import RunResult
from ctograph.viz.scene import CoverageScene, MapScene, pyplot, require_recorded

__all__ = ["ANIMATION_SUFFIXES", "check_animation", "frame_rows", "render_frames",
           "save_animation"]  # fmt: skip

#: File name endings :func:`save_animation` writes.
ANIMATION_SUFFIXES = (".mp4", ".gif")
#: Frame size at ``dpi=100``, pixels (width, height): multiples of 16, as H.264 wants.
FRAME_INCHES = (10.24, 5.12)
#: Frames per second a GIF can hold: its frame delays are whole hundredths of a second.
GIF_MAX_FPS = 50
#: Most frames per second of an MP4.
MAX_FPS = 240


def check_animation(
    path, every: int = 1, fps: float = 30, dpi: float = 100, kind: str | None = None
) -> str:
    """The writer for ``path`` (``"mp4"`` or ``"gif"``); ConfigError if it cannot be written.

    Checks the format (``kind``, by default the file name's ending), that an
    MP4 can be encoded (imageio-ffmpeg: ``pip install 'ctograph[video]'``), and
    ``every`` >= 1, ``fps`` in [1, 240] (a GIF: [1, 50]), ``dpi`` in [10, 400].
    """
    kind = Path(path).suffix.lower()[1:] if kind is None else kind
    if f".{kind}" not in ANIMATION_SUFFIXES:
        raise ConfigError(f"{path}: an animation's file name must end in .mp4 or .gif")
    if kind == "mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise ConfigError(
                f"{path}: writing MP4 needs imageio-ffmpeg: pip install 'ctograph[video]' "
                "(or write a .gif)"
            ) from None
    if isinstance(every, bool) or not isinstance(every, int | np.integer) or every < 1:
        raise ConfigError(f"every={every!r}: must be an integer >= 1")
    top = GIF_MAX_FPS if kind == "gif" else MAX_FPS
    if not 1 <= fps <= top:
        raise ConfigError(f"fps={fps:g}: must be in [1, {top}] for a .{kind}")
    if not 10 <= dpi <= 400:
        raise ConfigError(f"dpi={dpi:g}: must be in [10, 400]")
    return kind


def frame_rows(n_steps: int, every: int) -> list[int]:
    """Rows of the tracks shown: 0, K, 2K, ... and the last row T (the end of the run)."""
    rows = list(range(0, n_steps + 1, every))
    if rows[-1] != n_steps:
        rows.append(n_steps)
    return rows


class _Figure:
    """The animation's figure: map, coverage panel, legend and a title, blitted per frame."""

    def __init__(self, result: RunResult, dpi: float):
        plt = pyplot()
        s = result.scenario
        self.result = result
        self.fig = plt.figure(figsize=FRAME_INCHES, dpi=dpi, facecolor="white")
        map_ax = self.fig.add_axes((0.065, 0.09, 0.42, 0.82))
        cov_ax = self.fig.add_axes((0.585, 0.45, 0.39, 0.43))
        self.map = MapScene(map_ax, result, animated=True)
        self.coverage = CoverageScene(cov_ax, result.counts, s.n_targets, animated=True)
        handles = self.map.legend_handles() + [self.coverage.fraction_line,
                                               self.coverage.rho_line]  # fmt: skip
        self.fig.legend(handles=handles, loc="upper left", bbox_to_anchor=(0.575, 0.3),
                        ncols=2, fontsize=7.5, frameon=False)  # fmt: skip
        self.fig.text(0.5, 0.975, f"{result.algorithm}, seed {result.seed}: "
                      f"SR={s.sensor_range:g}  RV={s.target_speed:g}  UR={s.update_rate:g}  "
                      f"N={s.n_observers}  M={s.n_targets}", ha="center", va="top",
                      fontsize=10)  # fmt: skip
        self.status = self.fig.text(0.5, 0.935, "", ha="center", va="top", fontsize=9,
                                    animated=True)  # fmt: skip
        self.moving = (*self.map.moving, *self.coverage.moving, self.status)
        canvas = self.fig.canvas
        canvas.draw()
        self.background = canvas.copy_from_bbox(self.fig.bbox)

    def frame(self, row: int) -> np.ndarray:
        """(H, W, 3) uint8 picture of row ``row`` of the tracks."""
        s = self.result.scenario
        T = self.result.counts.size
        n_seen = self.map.show(row)
        rho = self.coverage.show(row)
        shown = "start" if row == 0 else f"step {row}/{T}"
        running = "" if rho is None else f"   running rho = {rho:.3f}"
        self.status.set_text(f"{shown}   observed {n_seen} of {s.n_targets}{running}")
        canvas = self.fig.canvas
        canvas.restore_region(self.background)
        for artist in self.moving:
            self.fig.draw_artist(artist)
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        pyplot().close(self.fig)


def render_frames(result: RunResult, every: int = 1, dpi: float = 100) -> Iterator[np.ndarray]:
    """The frames of the animation of a recorded run, one per row of :func:`frame_rows`.

    Parameters
    ----------
    result : RunResult
        A recorded run.
    every : int, default 1
        Show every K-th step.
    dpi : float, default 100
        Pixels per inch of the 10.24 x 5.12 inch frame (100: 1024 x 512 pixels).

    Yields
    ------
    ndarray of shape (H, W, 3), uint8
    """
    require_recorded(result)
    figure = _Figure(result, dpi)
    try:
        for row in frame_rows(result.counts.size, every):
            yield figure.frame(row)
    finally:
        figure.close()


def _pad(frame: np.ndarray, block: int) -> np.ndarray:
    # H.264 in yuv420p wants even sizes; ffmpeg's writer wants multiples of 16 (else it rescales)
    h, w = frame.shape[:2]
    ph, pw = -h % block, -w % block
    if not ph and not pw:
        return frame
    return np.pad(frame, ((0, ph), (0, pw), (0, 0)), constant_values=255)


def _write_mp4(frames, path: Path, fps: float, count: Callable[[], None]) -> None:
    import imageio_ffmpeg

    writer = None
    try:
        for frame in frames:
            frame = _pad(frame, 16)
            if writer is None:
                h, w = frame.shape[:2]
                writer = imageio_ffmpeg.write_frames(
                    str(path), (w, h), fps=fps, codec="libx264", quality=7,
                    macro_block_size=16, output_params=["-f", "mp4"], ffmpeg_log_level="error",
                )  # fmt: skip
                writer.send(None)
            writer.send(np.ascontiguousarray(frame))
            count()
    finally:
        if writer is not None:
            writer.close()


def _write_gif(frames, path: Path, fps: float, count: Callable[[], None]) -> None:
    from PIL import Image

    images = []
    for frame in frames:
        images.append(Image.fromarray(frame).quantize(colors=96, method=Image.Quantize.FASTOCTREE))
        count()
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:],
                   duration=round(1000 / fps), loop=0)  # fmt: skip


def save_animation(
    result: RunResult,
    path,
    every: int = 1,
    fps: float = 30,
    dpi: float = 100,
    progress: Callable[[int, int], None] | None = None,
    kind: str | None = None,
) -> Path:
    """Write the animation of a recorded run to ``path`` (``.mp4`` or ``.gif``), atomically.

    Parameters
    ----------
    result : RunResult
        A recorded run.
    path : str or Path
        Ends in ``.mp4`` (needs the extra ``[video]``) or ``.gif``.
    every : int, default 1
        Show every K-th step (and the last): ``len(frame_rows(T, every))`` frames.
    fps : float, default 30
        Frames per second of the file (a GIF holds at most 50).
    dpi : float, default 100
        Pixels per inch of the 10.24 x 5.12 inch frame.
    progress : callable, optional
        Called as ``progress(frames_done, frames_total)`` after each frame.
    kind : {"mp4", "gif"}, optional
        The format; by default from ``path``'s ending.
    """
    kind = check_animation(path, every, fps, dpi, kind)
    require_recorded(result)
    total = len(frame_rows(result.counts.size, int(every)))
    done = [0]

    def count():
        done[0] += 1
        if progress is not None:
            progress(done[0], total)

    frames = render_frames(result, int(every), dpi)
    write = _write_mp4 if kind == "mp4" else _write_gif
    with atomic_path(path) as tmp:
        write(frames, tmp, float(fps), count)
    return Path(path)
