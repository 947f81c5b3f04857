"""Matplotlib rendering of ``TargetTrackingEnv`` (the reference ``Display2D``, coco66/ttenv
`ttenv/display_wrapper.py`).

The left panel is the global map (visit frequency + obstacles, robot, sensor sector, targets,
beliefs with their 95% ellipses, the five local-patch outlines); the right side shows the five
egocentric local maps in the reference's 3x3 layout.

``rgb_array`` mode draws on a private ``Figure`` + ``FigureCanvasAgg`` so that no pyplot or
global backend state is touched; only ``human`` mode goes through pyplot. The figure, the axes
and the image artists are built once and updated in place; only the few small per-frame
artists (markers, paths, ellipses, patches) are re-created, which keeps a frame cheap.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.image import AxesImage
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


class Renderer:
    """Draws one ``TargetTrackingEnv``; ``draw()`` returns an RGB frame or shows a window."""

    def __init__(self, env: TargetTrackingEnv):
        self.env = env
        self._fig: Figure | None = None
        self._human = False
        self._dynamic: list[Artist] = []

    # ------------------------------------------------------------------ figure -------------
    def _build(self, human: bool) -> None:
        """Create the figure, the axes and the persistent image artists."""
        env = self.env
        if human:
            import matplotlib.pyplot as plt  # only human mode touches pyplot's state

            plt.ion()
            fig = plt.figure(figsize=FIGSIZE, dpi=DPI)
        else:
            fig = Figure(figsize=FIGSIZE, dpi=DPI)
            FigureCanvasAgg(fig)  # attaches itself as fig.canvas
        gs = fig.add_gridspec(
            3, 6, left=0.04, right=0.99, bottom=0.06, top=0.93, wspace=0.08, hspace=0.2
        )
        ax = fig.add_subplot(gs[:, :3])
        lo, hi = env.grid.mapmin, env.grid.mapmax
        extent = (lo[0], hi[0], lo[1], hi[1])
        self._bg = ax.imshow(
            np.zeros(env.grid.occ.shape),
            cmap="gray_r",
            vmin=0.0,
            vmax=2.0,
            origin="lower",
            extent=extent,
            interpolation="nearest",
        )
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
        self._title = ax.set_title("", fontsize=10)
        self._text = ax.text(
            0.01,
            0.99,
            "",
            transform=ax.transAxes,
            va="top",
            ha="left",
            fontsize=7,
            family="monospace",
            bbox=dict(facecolor="white", alpha=0.7, lw=0),
            zorder=10,
        )
        self._ax: Axes = ax

        half = env.im_size * env.grid.res / 2
        blank = np.zeros((env.im_size, env.im_size))
        self._local: dict[int, AxesImage] = {}
        for ch, (row, col) in PANEL_LAYOUT.items():
            pax = fig.add_subplot(gs[row, 3 + col])
            # origin lower: row i (forward) grows upwards; column j=0 is the leftmost lateral.
            # gray_r on [-1, 1] matches the global map: free white, visited grey, obstacle black.
            self._local[ch] = pax.imshow(
                blank,
                vmin=-1.0,
                vmax=1.0,
                cmap="gray_r",
                origin="lower",
                extent=(-half, half, 0.0, 2 * half),
                interpolation="nearest",
            )
            pax.set_xticks([])
            pax.set_yticks([])
            pax.set_title(PANEL_LABELS[ch], fontsize=7, pad=2)
        fig.text(0.745, 0.015, "local maps (forward up)", ha="center", fontsize=8)
        self._fig = fig
        self._human = human

    def _window_closed(self) -> bool:
        import matplotlib.pyplot as plt

        return not plt.fignum_exists(self._fig.number)

    # ------------------------------------------------------------------ frame --------------
    def _update(self) -> None:
        """Refresh the images and re-create the per-frame artists from the env state."""
        env, ax = self.env, self._ax
        for art in self._dynamic:
            art.remove()
        dyn: list[Artist] = []

        self._bg.set_data(env.visit_freq + 2.0 * env.grid.occ)
        maps = env._local_maps()
        for ch in range(5):
            self._local[ch].set_data(maps[ch])

        x, y, th = (float(v) for v in env.agent)
        c, s = math.cos(th), math.sin(th)
        # Sensor sector: arc and both edges in one Wedge, lightly filled.
        dyn.append(
            ax.add_patch(
                Wedge(
                    (x, y),
                    env.sensor_range,
                    math.degrees(th - env.fov / 2),
                    math.degrees(th + env.fov / 2),
                    facecolor=(0.0, 0.0, 1.0, 0.15),
                    edgecolor=(0.0, 0.0, 1.0, 0.6),
                    lw=1.0,
                )
            )
        )
        for corners in patch_polygons(env.agent, env.im_size * env.grid.res):
            dyn.append(
                ax.add_patch(
                    Polygon(
                        corners, closed=True, fill=False, edgecolor="tab:blue", lw=0.7, alpha=0.8
                    )
                )
            )

        path = np.asarray(env.agent_path)
        dyn += ax.plot(path[:, 0], path[:, 1], ".", color="blue", ms=2)
        tri = _TRIANGLE @ np.array([[c, s], [-s, c]])  # rotate the marker to the heading
        dyn += ax.plot([x], [y], marker=tri, color="blue", ms=11, ls="none")

        # One path per target ((T, N, 2) -> target i is [:, i]); the reference shared one list.
        tpath = np.asarray(env.target_path)
        for i in range(env.num_targets):
            dyn += ax.plot(tpath[:, i, 0], tpath[:, i, 1], ".", color="red", ms=2)
        dyn += ax.plot(env.targets[:, 0], env.targets[:, 1], "o", color="red", ms=5)

        for i in range(env.num_targets):
            m = env.belief_mean[i, :2]
            for block, color in ((slice(0, 2), "green"), (slice(2, 4), "magenta")):
                w, h, ang = covariance_ellipse(m, env.belief_cov[i, block, block])
                dyn.append(
                    ax.add_patch(
                        Ellipse(
                            tuple(m),
                            w,
                            h,
                            angle=ang,
                            facecolor="none",
                            edgecolor=color,
                            alpha=0.5,
                            lw=1.2,
                        )
                    )
                )
        dyn += ax.plot(
            env.belief_mean[:, 0],
            env.belief_mean[:, 1],
            "o",
            mfc="none",
            mec="green",
            ms=7,
            mew=1.5,
        )

        self._title.set_text(f"t = {env.t}")
        speeds = np.hypot(env.targets[:, 2], env.targets[:, 3])
        lines = [f"target {i} speed {v:.2f} m/s" for i, v in enumerate(speeds)]
        lines.append(f"robot x {x:.1f} y {y:.1f} th {math.degrees(th):.0f} deg")
        self._text.set_text("\n".join(lines))
        self._dynamic = dyn

    def draw(self, human: bool = False) -> np.ndarray | None:
        """Render the current state: an (H, W, 3) uint8 frame, or None after showing it."""
        if getattr(self.env, "grid", None) is None:
            raise RuntimeError("call env.reset() before env.render()")
        if self._fig is None or self._human != human or (human and self._window_closed()):
            self.close()
            self._build(human)
        self._update()
        if human:
            import matplotlib.pyplot as plt

            self._fig.canvas.draw_idle()
            plt.pause(1e-3)  # lets the GUI event loop paint without blocking the caller
            return None
        self._fig.canvas.draw()
        return np.asarray(self._fig.canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        """Release the figure (and its window in human mode)."""
        if self._fig is not None and self._human:
            import matplotlib.pyplot as plt

            plt.close(self._fig)
        self._fig = None
        self._dynamic = []
