"""Animations of a simulation: frames of the field snapshot figure, written to GIF or MP4.

Each frame is the snapshot figure (:func:`~persimon.plotting.plot_field_snapshot`) at one
sample time, with the field taken from the simulation's exact full-field snapshots (no
fixed-step approximation). The figure is built once and its artists are moved from frame to
frame, about three times faster than redrawing it (measured on the demo: 1.5 s
against 4.0 s of CPU for 31 frames of 2 019 points).

GIFs are written with Pillow; MP4s with the ffmpeg binary that ships inside the
``imageio-ffmpeg`` wheel (:func:`imageio_ffmpeg.get_ffmpeg_exe`), so no system ffmpeg is
needed.
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from persimon._arrays import unique
from persimon._io import atomic_write
from persimon.errors import InputError

__all__ = [
    "ANIMATION_FORMATS",
    "Frames",
    "animate",
    "ensure_snapshots",
    "frame_times",
    "render_frames",
    "robot_states",
    "write_animation",
]

FloatArray = NDArray[np.float64]

#: File suffixes :func:`write_animation` understands.
ANIMATION_FORMATS = (".gif", ".mp4")


@dataclass(frozen=True)
class Frames:
    """Rendered animation frames.

    Attributes
    ----------
    times : ndarray, shape (F,)
        Simulation time of each frame (s).
    images : ndarray of uint8, shape (F, H, W, 3)
        RGB pixels.
    waiting : ndarray of bool, shape (F, R)
        Robots stopped by the collision supervisor in each frame.
    fps : float
        Intended playback rate (frames per second).
    """

    times: FloatArray
    images: NDArray[np.uint8]
    waiting: NDArray[np.bool_]
    fps: float

    def __len__(self) -> int:
        return int(self.times.size)

    def paletted(self) -> list[Any]:
        """Every frame as a Pillow ``P`` image sharing one 128-colour palette.

        The figures have few colours, so a shared adaptive palette loses nothing visible,
        keeps colours steady across frames and makes GIF and PNG frames about four times
        smaller than RGB. The palette is taken from up to eight frames spread over the whole
        animation, not from the first alone: a run that starts from a zero field has no
        field circles in its first frame, and their green would map to grey.
        """
        from PIL import Image

        picks = unique(np.round(np.linspace(0, len(self) - 1, min(len(self), 8))).astype(int))
        montage = np.concatenate([self.images[k] for k in picks], axis=0)
        palette = Image.fromarray(montage).quantize(colors=128, method=Image.Quantize.MEDIANCUT)
        return [
            Image.fromarray(im).quantize(palette=palette, dither=Image.Dither.NONE)
            for im in self.images
        ]

    def pngs(self) -> list[bytes]:
        """Every frame as (paletted) PNG bytes, for the HTML report's player."""
        out = []
        for im in self.paletted():
            buf = io.BytesIO()
            im.save(buf, format="PNG")
            out.append(buf.getvalue())
        return out


def frame_times(simulation: Any, n_frames: int | None = None) -> FloatArray:
    """The snapshot times to animate: all of them, or ``n_frames`` evenly spread ones.

    Raises
    ------
    InputError
        If the simulation kept no full-field snapshots.
    """
    st = getattr(simulation, "snapshot_times", None)
    if st is None or getattr(simulation, "snapshots", None) is None or len(st) == 0:
        msg = (
            "the simulation has no field snapshots to animate; simulate with snapshot_times "
            "or pass it through persimon.plotting.ensure_snapshots"
        )
        raise InputError(msg)
    st = np.asarray(st, dtype=np.float64)
    if n_frames is None or n_frames >= st.size:
        return st.copy()
    if n_frames < 1:
        msg = f"n_frames must be >= 1 (got {n_frames})"
        raise InputError(msg)
    idx = unique(np.round(np.linspace(0, st.size - 1, n_frames)).astype(np.intp))
    out: FloatArray = st[idx]
    return out


def ensure_snapshots(
    scenario: Any, simulation: Any, n_frames: int = 60, *, times: ArrayLike | None = None
) -> Any:
    """``simulation`` itself if it kept field snapshots, else an exact re-run that keeps them.

    The re-run follows the simulation's own trajectories (stops included) from a zero field
    with ``n_frames + 1`` evenly spaced snapshot times (or at ``times``, s, which forces a
    re-run), using the exact event-driven simulator, and must reproduce the file's final
    field, per-point peaks and sampled maximum field; a run that started from another field or
    used random production cannot be reproduced and is refused.

    Raises
    ------
    InputError
        If the re-run does not reproduce the file.
    """
    st = getattr(simulation, "snapshot_times", None)
    if (
        times is None
        and st is not None
        and len(st)
        and getattr(simulation, "snapshots", None) is not None
    ):
        return simulation
    from persimon.sim import simulate

    t0 = float(simulation.t_start)
    if times is None:
        times = np.linspace(t0, t0 + float(simulation.duration), int(n_frames) + 1)
    rerun = simulate(
        scenario,
        list(simulation.trajectories),
        float(simulation.duration),
        samples=max(2, int(np.size(simulation.times))),
        snapshot_times=np.asarray(times, dtype=np.float64),
    )
    # The final field alone is not enough: a field that started high (--initial-field) is
    # often forgotten by the end, while the early frames would silently show the wrong field.
    # The per-point peaks and the sampled maximum (which include t = 0) catch that.
    pairs = [(simulation.final_field, rerun.final_field),
             (simulation.peak_per_point, rerun.peak_per_point)]
    if np.size(simulation.times) == np.size(rerun.times) and np.allclose(
        simulation.times, rerun.times, rtol=0, atol=1e-9 * max(1.0, abs(t0) + simulation.duration)
    ):
        pairs.append((simulation.max_field, rerun.max_field))
    for a, b in pairs:
        want = np.asarray(a, dtype=np.float64)
        got = np.asarray(b, dtype=np.float64)
        scale = max(1.0, float(np.max(np.abs(want), initial=0.0)))
        if want.shape != got.shape or float(np.max(np.abs(want - got), initial=0.0)) > 1e-6 * scale:
            msg = (
                "the simulation file has no field snapshots there and re-running its "
                "trajectories from a zero field does not reproduce it (it started from "
                "another field or used random production); simulate again with "
                "--snapshots N to keep the field"
            )
            raise InputError(msg)
    return rerun


def robot_states(
    scenario: Any, simulation: Any, times: ArrayLike
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Robot positions and waiting flags at ``times``.

    Parameters
    ----------
    scenario : Scenario
    simulation : SimulationResult
        Uses ``trajectories`` (one ``Trajectory`` per robot, scenario order).
    times : array_like, shape (F,)
        Seconds, within every trajectory.

    Returns
    -------
    positions : ndarray, shape (F, R, 2)
        Metres.
    waiting : ndarray of bool, shape (F, R)
        True where the robot is inside a stop of its trajectory (two knots with equal ``s``),
        i.e. waiting for a collision zone.
    """
    t = np.asarray(times, dtype=np.float64)
    trajs = simulation.trajectories
    if len(trajs) != len(scenario.robots):
        msg = (
            f"the simulation has {len(trajs)} robot trajectories but the scenario has "
            f"{len(scenario.robots)} robots; pass the simulation of the same scenario"
        )
        raise InputError(msg)
    pos = np.zeros((t.size, len(trajs), 2))
    waiting = np.zeros((t.size, len(trajs)), dtype=bool)
    for r, (robot, tr) in enumerate(zip(scenario.robots, trajs, strict=True)):
        tt = np.clip(t, tr.t[0], tr.t[-1])
        s = tr.position(tt)  # the exact (piecewise-quadratic) motion, not chords
        pos[:, r] = np.asarray(robot.path.point_at(s), dtype=np.float64).reshape(t.size, 2)
        # A stop is a knot interval with no progress; the time is inside one if the knot
        # interval containing it has equal end arc lengths.
        k = np.clip(np.searchsorted(tr.t, tt, side="right") - 1, 0, tr.t.size - 2)
        waiting[:, r] = tr.s[k + 1] == tr.s[k]
    return pos, waiting


def _field_at(simulation: Any, times: FloatArray) -> FloatArray:
    st = np.asarray(simulation.snapshot_times, dtype=np.float64)
    snaps = np.asarray(simulation.snapshots, dtype=np.float64)
    idx = np.searchsorted(st, times)
    idx = np.clip(idx, 0, st.size - 1)
    bad = np.abs(st[idx] - times) > 1e-9 * max(1.0, float(np.max(np.abs(st))))
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        msg = (
            f"frame time {times[k]} s is not a snapshot time of the simulation; animate only "
            "at its snapshot_times"
        )
        raise InputError(msg)
    return snaps[idx]


def render_frames(
    scenario: Any,
    simulation: Any,
    *,
    n_frames: int | None = 60,
    fps: float = 12.0,
    size: tuple[float, float] = (6.4, 5.6),
    dpi: float = 80,
    progress: bool = True,
    title: str | None = None,
) -> Frames:
    """Render the animation frames of ``simulation`` (see :func:`animate`)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from persimon.plotting._field import plot_field_snapshot

    simulation = ensure_snapshots(scenario, simulation, 60 if n_frames is None else n_frames)
    times = frame_times(simulation, n_frames)
    steps = np.diff(times)
    subset = n_frames is not None and times.size < np.size(simulation.snapshot_times)
    if subset and steps.size > 1 and float(np.ptp(steps)) > 1e-6 * float(steps.max()):
        # A subset of the kept snapshots is unevenly spaced (50 snapshots, 40 frames: steps
        # of one and two snapshots); re-run exactly at evenly spaced times where the file
        # allows it, else keep the snapshots.
        even = np.linspace(float(times[0]), float(times[-1]), times.size)
        try:
            simulation = ensure_snapshots(scenario, simulation, times=even)
            times = even
        except InputError:
            pass
    fields = _field_at(simulation, times)
    if fields.shape[1] != len(scenario.points.xy):
        msg = (
            f"the simulation has {fields.shape[1]} points but the scenario has "
            f"{len(scenario.points.xy)}; pass the simulation of the same scenario"
        )
        raise InputError(msg)
    positions, waiting = robot_states(scenario, simulation, times)
    # One scale for the whole animation, so circle sizes compare across frames.
    reference = float(fields.max()) if fields.size and fields.max() > 0 else 1.0

    fig = Figure(figsize=size, dpi=dpi, layout="compressed")
    canvas: Any = FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    art = plot_field_snapshot(
        scenario,
        fields[0],
        positions[0],
        ax,
        time=float(times[0]),
        waiting=waiting[0],
        reference=reference,
    )
    if title:
        ax.set_title(title)
    # Freeze the layout after the first draw: constrained layout would otherwise re-solve it
    # every frame (slow) and could jitter as the time stamp changes width.
    canvas.draw()
    fig.set_layout_engine("none")
    w, h = canvas.get_width_height()
    images = np.empty((times.size, h, w, 3), dtype=np.uint8)

    with _Progress(progress, times.size, "rendering frames") as advance:
        for k in range(times.size):
            art.update(fields[k], positions[k], float(times[k]), waiting[k])
            canvas.draw()
            images[k] = np.asarray(canvas.buffer_rgba())[..., :3]
            advance()
    return Frames(times, images, waiting, float(fps))


class _Progress:
    """A rich progress bar on stderr (or nothing), used as ``with _Progress(...) as advance``."""

    def __init__(self, enabled: bool, total: int, what: str) -> None:
        self.enabled = enabled
        self.total = total
        self.what = what
        self._bar: Any = None

    def __enter__(self) -> Any:
        if not self.enabled:
            return lambda: None
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

        self._bar = Progress(
            "[progress.description]{task.description}",
            BarColumn(),
            MofNCompleteColumn(),
            TimeRemainingColumn(),
            console=Console(stderr=True),
            transient=True,
        )
        self._bar.__enter__()
        task = self._bar.add_task(self.what, total=self.total)
        return lambda: self._bar.advance(task)

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.__exit__(*exc)


def _write_gif(tmp: Path, frames: Frames) -> None:
    first, *rest = frames.paletted()
    first.save(
        tmp,
        format="GIF",
        save_all=True,
        append_images=rest,
        duration=round(1000 / frames.fps),
        loop=0,
        optimize=False,
    )


def _write_mp4(tmp: Path, frames: Frames) -> None:
    import imageio_ffmpeg

    h, w = frames.images.shape[1:3]
    # yuv420p (what every player decodes) needs even sizes; pad by edge replication.
    ph, pw = (-h) % 2, (-w) % 2
    writer = imageio_ffmpeg.write_frames(
        str(tmp),
        (w + pw, h + ph),
        fps=frames.fps,
        codec="libx264",
        pix_fmt_in="rgb24",
        pix_fmt_out="yuv420p",
        macro_block_size=1,
        quality=7,
        ffmpeg_log_level="error",
        output_params=["-f", "mp4"],
    )
    writer.send(None)
    for im in frames.images:
        if ph or pw:
            im = np.pad(im, ((0, ph), (0, pw), (0, 0)), mode="edge")
        writer.send(np.ascontiguousarray(im))
    writer.close()


def write_animation(frames: Frames, path: str | os.PathLike[str]) -> Path:
    """Write ``frames`` to ``path`` (``.gif`` or ``.mp4``) atomically."""
    target = Path(path)
    suffix = target.suffix.lower()
    if suffix not in ANIMATION_FORMATS:
        msg = (
            f"animation file {str(target)!r} must end in .gif or .mp4 (got "
            f"{suffix or 'no suffix'!r})"
        )
        raise InputError(msg)
    if len(frames) == 0:
        msg = "an animation needs at least one frame (got 0)"
        raise InputError(msg)
    write = _write_gif if suffix == ".gif" else _write_mp4
    return atomic_write(target, lambda tmp: write(tmp, frames))


def animate(
    scenario: Any,
    simulation: Any,
    path: str | os.PathLike[str] | Sequence[str | os.PathLike[str]],
    *,
    n_frames: int | None = 60,
    fps: float = 12.0,
    size: tuple[float, float] = (6.4, 5.6),
    dpi: float = 80,
    progress: bool = True,
    title: str | None = None,
) -> Frames:
    """Animate a simulation to one or more GIF / MP4 files.

    Parameters
    ----------
    scenario : Scenario
    simulation : SimulationResult
        Its ``snapshot_times (S,)`` and ``snapshots (S, N)`` (the exact field at those times)
        give the frames; without snapshots it is re-run exactly (:func:`ensure_snapshots`).
        One ``Trajectory`` per robot gives the positions; stops in a trajectory (waiting for a
        collision zone) show as a hollow, dashed footprint labelled "waiting".
    path : path-like or sequence of path-like
        Output file(s), ``.gif`` or ``.mp4``; each is written atomically.
    n_frames : int or None
        Frames, evenly spread over the snapshots (``None``: every snapshot).
    fps : float
        Playback frames per second.
    size : (float, float)
        Figure size in inches; with ``dpi``, the frame size in pixels.
    dpi : float
    progress : bool
        Show a progress bar on stderr.
    title : str, optional

    Returns
    -------
    Frames
        The rendered frames (reuse them for the HTML report).
    """
    paths = [path] if isinstance(path, str | os.PathLike) else list(path)
    for p in paths:
        if Path(p).suffix.lower() not in ANIMATION_FORMATS:
            msg = f"animation file {str(p)!r} must end in .gif or .mp4"
            raise InputError(msg)
    frames = render_frames(
        scenario,
        simulation,
        n_frames=n_frames,
        fps=fps,
        size=size,
        dpi=dpi,
        progress=progress,
        title=title,
    )
    for p in paths:
        write_animation(frames, p)
    return frames
