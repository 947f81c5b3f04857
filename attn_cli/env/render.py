"""Matplotlib rendering of ``TargetTrackingEnv`` (the reference ``Display2D``, coco66/ttenv
`ttenv/display_wrapper.py`).

The left panel is the global map (visit frequency + obstacles, robot, sensor sector, targets,
beliefs with their 95% ellipses, the five local-patch outlines); the right side shows the five
egocentric local maps in the reference's 3x3 layout; a status line above the map gives the
step, the reward, whether the targets were discovered and the collisions.

A frame is drawn on a private ``Figure`` + ``FigureCanvasAgg``, so no pyplot or global backend
state is touched; ``human`` mode shows that same frame in a pyplot window. Speed (a video of
an episode renders 100+ frames): the static part (axes, ticks, labels) is drawn once and kept
as a background; per frame the maps are painted into it with numpy (nearest-neighbour, as
``imshow(interpolation="nearest")`` would), the shapes are drawn over them with matplotlib's
Agg (blitting, ``draw_artist``) and the two text lines with Pillow. A frame is a pure function
of the environment's state: the same state gives the same pixels, whatever came before.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib as mpl
import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Ellipse, Polygon, Wedge

from attn_cli.env.geometry import PATCH_CORNERS

if TYPE_CHECKING:
    from attn_cli.env.tracking_env import TargetTrackingEnv

FIGSIZE = (10.0, 5.6)  # inches; at DPI this gives an 800 x 448 frame
DPI = 80
# Local-map panels: channel -> (row, col) in the 3x3 grid and its label (as `Display2D.render`
# with `local_view` in coco66/ttenv `ttenv/display_wrapper.py`).
PANEL_LAYOUT = {0: (1, 1), 1: (1, 0), 2: (1, 2), 3: (0, 1), 4: (2, 1)}
PANEL_LABELS = ("0 occupancy", "1 left", "2 right", "3 far front", "4 back")
# An isosceles triangle pointing along +x: the equilateral "^" marker hides the heading.
_TRIANGLE = np.array([[1.0, 0.0], [-0.6, 0.55], [-0.6, -0.55], [1.0, 0.0]])
_CMAP_N = 256  # entries of matplotlib's colormap look-up tables
# gray_r as RGB bytes: free white, visited grey, obstacle black (the maps' colours).
_GRAY_R = mpl.colormaps["gray_r"](np.arange(_CMAP_N), bytes=True)[:, :3]


def covariance_ellipse(
    mean2: np.ndarray, cov2: np.ndarray, confidence: float = 0.95
) -> tuple[float, float, float]:
    """Full axes (width, height) and angle (degrees, in (-90, 90]) of the confidence ellipse.

    For a 2-D Gaussian the squared Mahalanobis distance is chi2(2), whose quantile is
    c^2 = -2 ln(1 - confidence) (c = 2.448 at 95%); an axis is 2 sqrt(eigenvalue) c. The width
    is along the major eigenvector. ``mean2`` (the centre) does not change the shape; it is
    only checked, so that a call site cannot swap the arguments silently.
    """
    mean2 = np.asarray(mean2, dtype=np.float64)
    cov2 = np.asarray(cov2, dtype=np.float64)
    if mean2.shape != (2,) or cov2.shape != (2, 2):
        raise ValueError(f"need mean (2,) and cov (2, 2), got {mean2.shape} and {cov2.shape}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence={confidence!r} must be in (0, 1)")
    c = math.sqrt(-2.0 * math.log(1.0 - confidence))
    vals, vecs = np.linalg.eigh(0.5 * (cov2 + cov2.T))  # ascending eigenvalues
    vals = np.maximum(vals, 0.0)  # round-off can make a PSD matrix slightly indefinite
    major = vecs[:, 1]
    angle = math.degrees(math.atan2(major[1], major[0]))
    angle = 90.0 - (90.0 - angle) % 180.0  # an ellipse is symmetric: fold into (-90, 90]
    return 2.0 * c * math.sqrt(vals[1]), 2.0 * c * math.sqrt(vals[0]), angle


def patch_polygons(agent: np.ndarray, side: float) -> np.ndarray:
    """Global corners (5, 4, 2) of the five local patches for the pose [x, y, theta].

    Local frame: lateral axis to the robot's right (sin th, -cos th), forward (cos th, sin th),
    the same frame as ``TargetTrackingEnv._local_maps``.
    """
    x, y, th = (float(v) for v in agent)
    right = np.array([math.sin(th), -math.cos(th)])
    fwd = np.array([math.cos(th), math.sin(th)])
    unit = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])  # (lat, fwd) square
    local = (np.asarray(PATCH_CORNERS)[:, None, :] + unit[None]) * side  # (5, 4, 2)
    return np.array([x, y]) + local[..., :1] * right + local[..., 1:] * fwd


def _nearest(edge: float) -> int:
    return math.floor(edge + 0.5)


class _Raster:
    """A data grid painted straight into the frame over an axes' box, nearest-neighbour, with
    ``origin="lower"`` (row 0 at the bottom) and gray_r on [vmin, vmax]. The pixels under the
    axes' frame (one on each side) are left to it, so the frame need not be drawn again."""

    def __init__(self, ax: Axes, shape: tuple[int, int], vmin: float, vmax: float, height: int):
        x0, y0, x1, y1 = ax.get_window_extent().extents  # display pixels, y up
        ny, nx = shape
        # Agg snaps the frame's 1-pixel lines to the pixel nearest each edge; the pixels
        # between them are painted, each with the cell under its centre.
        cols = np.arange(_nearest(x0) + 1, _nearest(x1))
        rows = np.arange(_nearest(height - y1) + 1, _nearest(height - y0))
        self.cols = slice(int(cols[0]), int(cols[-1]) + 1)
        self.rows = slice(int(rows[0]), int(rows[-1]) + 1)
        cx = np.clip(np.floor((cols + 0.5 - x0) / (x1 - x0) * nx).astype(np.intp), 0, nx - 1)
        cy = np.floor((height - rows - 0.5 - y0) / (y1 - y0) * ny).astype(np.intp)
        self.flat = np.clip(cy, 0, ny - 1)[:, None] * nx + cx[None, :]
        self.vmin, self.scale = float(vmin), _CMAP_N / (float(vmax) - float(vmin))

    def paint(self, rgb: np.ndarray, data: np.ndarray) -> None:
        q = ((np.asarray(data, dtype=np.float64).ravel() - self.vmin) * self.scale).astype(np.intp)
        cells = _GRAY_R[np.clip(q, 0, _CMAP_N - 1)]  # one colour per cell, then per pixel
        rgb[self.rows, self.cols] = cells[self.flat]


class _TextLine:
    """Text painted into the frame with Pillow (matplotlib's DejaVu fonts), optionally on a
    translucent white box: a few hundred microseconds where a matplotlib Text costs several
    milliseconds."""

    def __init__(self, xy: tuple[int, int], size_px: int, mono: bool, box: bool):
        from PIL import ImageFont

        name = "DejaVuSansMono.ttf" if mono else "DejaVuSans.ttf"
        self.font = ImageFont.truetype(
            str(Path(mpl.get_data_path(), "fonts", "ttf", name)), size_px
        )
        self.xy, self.box, self.line_h = xy, box, size_px + 2

    def paint(self, rgb: np.ndarray, text: str) -> None:
        from PIL import Image, ImageDraw

        lines = text.split("\n")
        w = max(int(self.font.getlength(line)) for line in lines) + 4
        h = self.line_h * len(lines) + 3
        x, y = self.xy
        w, h = min(w, rgb.shape[1] - x), min(h, rgb.shape[0] - y)
        mask = Image.new("L", (w, h))
        draw = ImageDraw.Draw(mask)
        for i, line in enumerate(lines):
            draw.text((2, 1 + i * self.line_h), line, font=self.font, fill=255)
        region = rgb[y : y + h, x : x + w].astype(np.float32)
        if self.box:
            region = region * 0.3 + 255.0 * 0.7
        alpha = np.asarray(mask, dtype=np.float32)[..., None] / 255.0
        rgb[y : y + h, x : x + w] = np.rint(region * (1.0 - alpha)).astype(np.uint8)


class Renderer:
    """Draws one ``TargetTrackingEnv``; ``draw()`` returns an RGB frame or shows a window."""

    def __init__(self, env: TargetTrackingEnv):
        self.env = env
        self._fig: Figure | None = None
        self._background = None
        self._window = None  # human mode: (pyplot figure, its AxesImage)

    # ------------------------------------------------------------------ figure -------------
    def _build(self) -> None:
        """Create the figure, its static part, and every artist a frame updates."""
        env = self.env
        fig = Figure(figsize=FIGSIZE, dpi=DPI)
        FigureCanvasAgg(fig)  # attaches itself as fig.canvas
        gs = fig.add_gridspec(
            3, 6, left=0.04, right=0.99, bottom=0.06, top=0.93, wspace=0.08, hspace=0.2
        )
        ax = fig.add_subplot(gs[:, :3])
        lo, hi = env.grid.mapmin, env.grid.mapmax
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
        self._ax: Axes = ax
        half = env.im_size * env.grid.res / 2
        local_axes = {}
        for ch, (row, col) in PANEL_LAYOUT.items():
            pax = fig.add_subplot(gs[row, 3 + col])
            # Row i (forward) grows upwards; column j=0 is the leftmost lateral.
            pax.set_xlim(-half, half)
            pax.set_ylim(0.0, 2 * half)
            pax.set_aspect("equal")
            pax.set_xticks([])
            pax.set_yticks([])
            pax.set_title(PANEL_LABELS[ch], fontsize=7, pad=2)
            local_axes[ch] = pax
        fig.text(0.745, 0.015, "local maps (forward up)", ha="center", fontsize=8)

        # Shapes over the global map, in drawing order; animated: left out of the background.
        self._sector = Wedge(
            (0.0, 0.0),
            env.sensor_range,
            0.0,
            1.0,
            facecolor=(0.0, 0.0, 1.0, 0.15),
            edgecolor=(0.0, 0.0, 1.0, 0.6),
            lw=1.0,
        )
        art: list[Artist] = [ax.add_patch(self._sector)]
        self._patches = [
            Polygon(np.zeros((4, 2)), closed=True, fill=False, edgecolor="tab:blue", lw=0.7)
            for _ in range(len(PATCH_CORNERS))
        ]
        for poly in self._patches:
            poly.set_alpha(0.8)
            art.append(ax.add_patch(poly))
        (self._path,) = ax.plot([], [], ".", color="blue", ms=2)
        (self._robot,) = ax.plot([], [], marker=_TRIANGLE, color="blue", ms=11, ls="none")
        art += [self._path, self._robot]
        n = env.num_targets
        self._target_paths = [ax.plot([], [], ".", color="red", ms=2)[0] for _ in range(n)]
        (self._targets,) = ax.plot([], [], "o", color="red", ms=5)
        art += [*self._target_paths, self._targets]
        self._ellipses = []
        for _ in range(n):
            for color in ("green", "magenta"):  # position and velocity blocks
                e = Ellipse((0.0, 0.0), 0.0, 0.0, facecolor="none", edgecolor=color, lw=1.2)
                e.set_alpha(0.5)
                self._ellipses.append(e)
                art.append(ax.add_patch(e))
        (self._beliefs,) = ax.plot([], [], "o", mfc="none", mec="green", ms=7, mew=1.5)
        art.append(self._beliefs)
        for a in art:
            a.set_animated(True)
        self._shapes = art

        canvas = fig.canvas
        canvas.draw()  # the static part: axes, ticks, labels (the animated shapes left out)
        self._background = canvas.copy_from_bbox(fig.bbox)
        height = int(round(fig.bbox.height))
        self._map = _Raster(ax, env.grid.occ.shape, 0.0, 2.0, height)
        self._local = {
            ch: _Raster(pax, (env.im_size, env.im_size), -1.0, 1.0, height)
            for ch, pax in local_axes.items()
        }
        # Text: the info box in the map's top-left corner, the status line above the map.
        left, top = self._map.cols.start, self._map.rows.start
        self._info = _TextLine((left + 3, top + 3), 10, mono=True, box=True)
        self._status = _TextLine((left - 2, max(top - 20, 0)), 12, mono=False, box=False)
        self._fig = fig

    # ------------------------------------------------------------------ frame --------------
    def _update(self) -> None:
        """Set every shape from the environment's state."""
        env = self.env
        x, y, th = (float(v) for v in env.agent)
        c, s = math.cos(th), math.sin(th)
        self._sector.set_center((x, y))
        self._sector.set_radius(env.sensor_range)
        self._sector.set_theta1(math.degrees(th - env.fov / 2))
        self._sector.set_theta2(math.degrees(th + env.fov / 2))
        for poly, corners in zip(
            self._patches, patch_polygons(env.agent, env.im_size * env.grid.res), strict=True
        ):
            poly.set_xy(corners)

        path = np.asarray(env.agent_path)
        self._path.set_data(path[:, 0], path[:, 1])
        self._robot.set_data([x], [y])
        self._robot.set_marker(_TRIANGLE @ np.array([[c, s], [-s, c]]))  # turned to the heading

        # One path per target ((T, N, 2) -> target i is [:, i]); the reference shared one list.
        tpath = np.asarray(env.target_path)
        for i, line in enumerate(self._target_paths):
            line.set_data(tpath[:, i, 0], tpath[:, i, 1])
        self._targets.set_data(env.targets[:, 0], env.targets[:, 1])

        k = 0
        for i in range(env.num_targets):
            m = env.belief_mean[i, :2]
            for block in (slice(0, 2), slice(2, 4)):
                w, h, ang = covariance_ellipse(m, env.belief_cov[i, block, block])
                e = self._ellipses[k]
                e.set_center((float(m[0]), float(m[1])))
                e.set_width(w)
                e.set_height(h)
                e.set_angle(ang)
                k += 1
        self._beliefs.set_data(env.belief_mean[:, 0], env.belief_mean[:, 1])

    def _info_text(self) -> str:
        env = self.env
        x, y, th = (float(v) for v in env.agent)
        speeds = np.hypot(env.targets[:, 2], env.targets[:, 3])
        lines = [f"target {i} speed {v:.2f} m/s" for i, v in enumerate(speeds)]
        lines.append(f"robot x {x:.1f} y {y:.1f} th {math.degrees(th):.0f} deg")
        return "\n".join(lines)

    def frame(self) -> np.ndarray:
        """The current state as an (H, W, 3) uint8 frame."""
        env = self.env
        if getattr(env, "grid", None) is None:
            raise RuntimeError("call env.reset() before env.render()")
        if self._fig is None:
            self._build()
        canvas = self._fig.canvas
        canvas.restore_region(self._background)
        rgba = np.asarray(canvas.buffer_rgba())
        rgb = rgba[..., :3]  # a view: the maps go straight into the canvas
        self._map.paint(rgb, env.visit_freq + 2.0 * env.grid.occ)
        maps = env._local_maps()
        for ch, raster in self._local.items():
            raster.paint(rgb, maps[ch])
        self._update()
        for a in self._shapes:
            self._fig.draw_artist(a)
        out = np.ascontiguousarray(np.asarray(canvas.buffer_rgba())[..., :3])
        self._info.paint(out, self._info_text())
        self._status.paint(out, status_line(env))
        return out

    def draw(self, human: bool = False) -> np.ndarray | None:
        """Render the current state: an (H, W, 3) uint8 frame, or None after showing it in a
        window (human mode)."""
        frame = self.frame()
        if not human:
            return frame
        import matplotlib.pyplot as plt  # only human mode touches pyplot's state

        if self._window is None or not plt.fignum_exists(self._window[0].number):
            plt.ion()
            win = plt.figure(figsize=FIGSIZE, dpi=DPI)
            wax = win.add_axes((0.0, 0.0, 1.0, 1.0))
            wax.set_axis_off()
            self._window = (win, wax.imshow(frame))
        else:
            self._window[1].set_data(frame)
        self._window[0].canvas.draw_idle()
        plt.pause(1e-3)  # lets the GUI event loop paint without blocking the caller
        return None

    def map_box(self) -> tuple[slice, slice]:
        """(rows, columns) of the global map's pixels in a frame, for figures that crop it."""
        if self._fig is None:
            raise RuntimeError("draw a frame first")
        return self._map.rows, self._map.cols

    def close(self) -> None:
        """Release the figure and the window (human mode)."""
        if self._window is not None:
            import matplotlib.pyplot as plt

            plt.close(self._window[0])
        self._window = None
        self._fig = None
        self._background = None


def status_line(env: TargetTrackingEnv) -> str:
    """``step 12/100   reward 0.534   discovered yes   collisions 0`` (with several targets,
    ``discovered 1/2``): the line above the global map."""
    found = np.asarray(env.discovered, dtype=bool)
    disc = ("yes" if found[0] else "no") if found.size == 1 else f"{int(found.sum())}/{found.size}"
    reward = getattr(env, "_reward", math.nan)
    return (
        f"step {env.t}/{env.episode_length}    reward {reward:.3f}    discovered {disc}    "
        f"collisions {env.num_collisions}"
    )
