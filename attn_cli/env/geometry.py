"""Grid geometry: cell conversion, Bresenham rays and ray fans, vectorised over rays.

Conventions (coco66/ttenv `ttenv/maps/map_utils.py`: `se2_to_cell`, `cell_to_se2`,
`is_collision_ray_cell`): a position p maps to the cell floor((p - mapmin) / res) per axis;
cell (cx, cy) has its centre at ((cx + 0.5) res, (cy + 0.5) res) + mapmin. Grids are stored
``grid[cy, cx]`` (row = y, counted bottom to top). Cells outside the grid count as blocked.
"""

from __future__ import annotations

import numpy as np

# Local min corners (lateral, forward) of the five patches, in units of the patch side:
# 0 ahead, 1 left, 2 right, 3 far ahead, 4 behind (lateral points to the robot's right).
PATCH_CORNERS = ((-0.5, 0.0), (-1.5, 0.0), (0.5, 0.0), (-0.5, 1.0), (-0.5, -1.0))

FAN_STEP = 0.05  # rad between two rays of a fan, as in the reference environment


def fan_angles(fov: float, step: float = FAN_STEP) -> np.ndarray:
    """Ray angles relative to the heading: [-fov/2, fov/2) in ``step`` increments.

    For the 120 degree sensor this is 42 rays from -1.0472 to +1.0028 rad (slightly
    asymmetric, as in the reference); for a full circle it is 126 rays.
    """
    return np.arange(-fov / 2.0, fov / 2.0, step)


def bresenham_offsets(
    dx: np.ndarray, dy: np.ndarray, k: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cells ``k`` of the Bresenham lines from the origin cell to integer offsets (dx, dy).

    ``dx``, ``dy`` have shape (R,) (one line each), ``k`` is a 1-D array of step indices along
    the major axis. Returns ``(ox, oy, valid)``, each (R, len(k)): the cell offsets (as
    float64 holding integers) and whether step k lies on the segment (k <= major length; both
    end cells are included).

    Closed form of the error recurrence of `bresenham2D` in coco66/ttenv
    `ttenv/maps/map_utils.py`: with major length D, minor length d and h = floor(D / 2), the
    minor coordinate has stepped ceil((k d - h) / D) times by step k.
    The float division is exact enough: a non-integer quotient is at least 1/D away from an
    integer, far more than one ulp.
    """
    adx = np.abs(dx)
    ady = np.abs(dy)
    steep = ady > adx  # ties are not steep
    major = np.maximum(adx, ady)
    minor = np.minimum(adx, ady)
    half = major // 2
    kk = np.asarray(k, dtype=np.float64)[None, :]
    m = np.ceil((kk * minor[:, None] - half[:, None]) / np.maximum(major, 1)[:, None])
    sx = np.sign(dx).astype(np.float64)
    sy = np.sign(dy).astype(np.float64)
    # The major axis advances with k, the minor one with m.
    ox = kk * np.where(steep, 0.0, sx)[:, None] + m * np.where(steep, sx, 0.0)[:, None]
    oy = kk * np.where(steep, sy, 0.0)[:, None] + m * np.where(steep, 0.0, sy)[:, None]
    valid = kk <= major[:, None]
    return ox, oy, valid


def bresenham_line(start: tuple[int, int], end: tuple[int, int]) -> np.ndarray:
    """All cells (N, 2) of the Bresenham line from ``start`` to ``end``, both included."""
    s = np.asarray(start, dtype=np.int64)
    d = np.asarray(end, dtype=np.int64) - s
    n = int(np.abs(d).max())
    ox, oy, _ = bresenham_offsets(d[:1], d[1:], np.arange(n + 1))
    return np.stack([ox[0] + s[0], oy[0] + s[1]], axis=1).astype(np.int64)


class GridLookup:
    """Blocked-cell and collision look-ups on one occupancy grid, precomputed per map.

    ``occupancy`` is a (ny, nx) array of 0/1 indexed [cy, cx]. The padded copy has a ring of
    ``PAD`` blocked cells, so cells near the grid (sensor rays, local maps, the first chunks
    of the targets' rays) are read by flat index without clipping, and far ones are clipped
    into the ring: either way "outside" reads blocked.
    """

    PAD = 64  # the smallest ring; ``pad`` widens it (a long sensor range, large local maps)

    def __init__(
        self,
        occupancy: np.ndarray,
        res: float,
        origin: tuple[float, float],
        pad: int | None = None,
    ):
        self.PAD = max(GridLookup.PAD, int(pad or 0))
        self.occ = np.ascontiguousarray(occupancy, dtype=bool)
        self.ny, self.nx = self.occ.shape
        self.res = float(res)
        self.mapmin = np.asarray(origin, dtype=np.float64)
        self.mapmax = self.mapmin + self.res * np.array([self.nx, self.ny], dtype=np.float64)
        p = self.PAD
        padded = np.ones((self.ny + 2 * p, self.nx + 2 * p), dtype=bool)
        padded[p:-p, p:-p] = self.occ
        self.blocked_padded = padded
        self._flat = padded.ravel()
        self._stride = padded.shape[1]

    # -- cells ---------------------------------------------------------------------------
    def cell_of(self, p: np.ndarray) -> np.ndarray:
        """Integer cell indices (..., 2) of positions (..., 2)."""
        return np.floor((np.asarray(p) - self.mapmin) / self.res).astype(np.int64)

    def centres(self) -> np.ndarray:
        """The (x, y) centre of every cell, shape (ny, nx, 2), indexed [cy, cx] as the grids."""
        xs = self.mapmin[0] + (np.arange(self.nx) + 0.5) * self.res
        ys = self.mapmin[1] + (np.arange(self.ny) + 0.5) * self.res
        return np.stack(np.meshgrid(xs, ys), axis=-1)

    def flat_index(self, cx: np.ndarray, cy: np.ndarray) -> np.ndarray:
        """Index into the flattened padded grid of cells within PAD of the grid."""
        p = self.PAD
        return ((cy + p) * self._stride + (cx + p)).astype(np.intp)

    def blocked(self, cx: np.ndarray, cy: np.ndarray) -> np.ndarray:
        """True where the cell is occupied or outside the grid (any shape, any distance)."""
        p = self.PAD
        cx = np.minimum(np.maximum(cx, -p), self.nx + p - 1)
        cy = np.minimum(np.maximum(cy, -p), self.ny + p - 1)
        return self._flat[self.flat_index(cx, cy)]

    # -- rays ------------------------------------------------------------------------------
    def ray_deltas(
        self, p: np.ndarray, start: np.ndarray, angles: np.ndarray, r_max: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Integer offsets (dx, dy), each (R,), from cell ``start`` to the end cells of rays
        of length r_max from p at global ``angles``.

        The reference rounds (p - mapmin)/res - 0.5 with numpy's half-to-even rounding.
        """
        ex = np.rint((p[0] - self.mapmin[0] + r_max * np.cos(angles)) / self.res - 0.5)
        ey = np.rint((p[1] - self.mapmin[1] + r_max * np.sin(angles)) / self.res - 0.5)
        return (ex - start[0]).astype(np.intp), (ey - start[1]).astype(np.intp)

    def line_of_sight_blocked(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """is_blocked(a, b) for one start ``a`` (2,) and many ends ``b`` (M, 2).

        True where any cell on the Bresenham ray cell(a) -> cell(b), both ends included,
        is blocked.
        """
        b = np.atleast_2d(b)
        sa = self.cell_of(a)
        delta = self.cell_of(b) - sa[None, :]
        n = int(np.abs(delta).max()) if delta.size else 0
        ox, oy, valid = bresenham_offsets(delta[:, 0], delta[:, 1], np.arange(n + 1))
        hit = self.blocked(ox + sa[0], oy + sa[1]) & valid
        return hit.any(axis=1)

    def _fan_table(self, reach: int) -> tuple[np.ndarray, np.ndarray]:
        """Bresenham cells of every offset within ``reach`` cells, as flat-index offsets.

        Returns (offsets (2r+1, 2r+1, r+1), major length (2r+1, 2r+1)), keyed by
        (dx + r, dy + r). Computed once per reach: a fan is then one gather.
        """
        key = (reach, self._stride)
        table = _FAN_TABLES.get(key)
        if table is None:
            r = np.arange(-reach, reach + 1)
            delta = np.stack(np.meshgrid(r, r, indexing="ij"), axis=-1).reshape(-1, 2)
            ox, oy, _ = bresenham_offsets(delta[:, 0], delta[:, 1], np.arange(reach + 1))
            flat = (
                (oy * self._stride + ox).astype(np.intp).reshape(2 * reach + 1, 2 * reach + 1, -1)
            )
            major = np.abs(delta).max(axis=1).reshape(2 * reach + 1, 2 * reach + 1)
            table = (flat, major)
            _FAN_TABLES[key] = table
        return table

    def fan(self, p: np.ndarray, angles: np.ndarray, r_max: float) -> RayFan:
        """Walk a fan of short rays (the sensor fan) from p, in one precomputed gather.

        Rays of r_max <= PAD cells from inside the map stay within the padding.
        """
        reach = int(np.ceil(r_max / self.res)) + 2
        start = self.cell_of(p)
        dx, dy = self.ray_deltas(p, start, angles, r_max)
        base = int(self.flat_index(start[0], start[1]))
        if reach <= FAN_TABLE_REACH:
            flat, major = self._fan_table(reach)
            idx = flat[dx + reach, dy + reach] + base
            length = major[dx + reach, dy + reach]
        else:  # the same cells, for these rays alone
            ox, oy, _ = bresenham_offsets(dx, dy, np.arange(reach + 1))
            idx = (oy * self._stride + ox).astype(np.intp) + base
            length = np.maximum(np.abs(dx), np.abs(dy))
        valid = np.arange(reach + 1)[None, :] <= length[:, None]
        return RayFan(p, idx, valid, self._flat[idx] & valid, self)

    def closest_obstacle_far(
        self, p: np.ndarray, angles: np.ndarray, r_max: float = 1000.0, chunk: int = 16
    ) -> tuple[float, int] | None:
        """(distance, ray index) of the closest obstacle along long rays, or None.

        Used for the targets' 2 pi / 1000 m fan. Rays are walked in chunks of ``chunk`` cells
        and the walk stops once no unwalked cell can beat the best hit: a cell k steps along
        the major axis lies at least (k - 0.5) res from p. The result equals walking every
        ray to its end and keeping the strict minimum in ray order, as the reference does.
        """
        start = self.cell_of(p)
        dx, dy = self.ray_deltas(p, start, angles, r_max)
        inside = 0 <= start[0] < self.nx and 0 <= start[1] < self.ny
        base = int(self.flat_index(start[0], start[1]))
        # Per ray: major/minor lengths and the flat-index steps along each axis.
        adx, ady = np.abs(dx), np.abs(dy)
        steep = ady > adx
        major = np.maximum(adx, ady)
        minor = np.minimum(adx, ady)
        sx, sy = np.sign(dx), np.sign(dy) * self._stride
        # float32 is exact here: every product and sum is an integer below 2^24, and a
        # non-integer quotient lies >= 1/major (>= 4e-4) from an integer, far above one ulp.
        f32 = np.float32
        step_major = np.where(steep, sy, sx).astype(f32)
        step_minor = np.where(steep, sx, sy).astype(f32)
        half = (major // 2).astype(f32)
        major_f = np.maximum(major, 1).astype(f32)
        minor_f = minor.astype(f32)
        base = f32(base)
        best, best_ray = r_max, -1
        ids = np.arange(len(angles))  # the rays still walking (sorted)
        k0 = 0
        while ids.size:
            k = np.arange(k0, k0 + chunk, dtype=np.float32)[None, :]
            if inside and k0 + chunk <= self.PAD:
                # Near the start: flat indices directly, no clipping needed.
                m = np.ceil((k * minor_f[:, None] - half[:, None]) / major_f[:, None])
                flat = (k * step_major[:, None] + m * step_minor[:, None] + base).astype(np.intp)
                valid = k <= major[:, None]
                hit = self._flat[flat] & valid
            else:
                ox, oy, valid = bresenham_offsets(dx, dy, k[0])
                flat = None
                hit = self.blocked(ox + start[0], oy + start[1]) & valid
            any_hit = hit.any(axis=1)
            if any_hit.any():
                sel = np.flatnonzero(any_hit)
                first = hit[sel].argmax(axis=1)
                if flat is not None:
                    hy_c, hx_c = np.divmod(flat[sel, first], self._stride)
                    hx_c, hy_c = hx_c - self.PAD, hy_c - self.PAD
                else:
                    hx_c, hy_c = ox[sel, first] + start[0], oy[sel, first] + start[1]
                hx = (hx_c + 0.5) * self.res + self.mapmin[0]
                hy = (hy_c + 0.5) * self.res + self.mapmin[1]
                ex, ey = hx - p[0], hy - p[1]
                d = np.sqrt(ex * ex + ey * ey)  # one formulation with the kernels
                i = int(np.argmin(d))  # ids are sorted, so ties go to the lower ray
                ray = int(ids[sel[i]])
                if d[i] < best or (d[i] == best and ray < best_ray):
                    best, best_ray = float(d[i]), ray
            k0 += chunk
            if best < (k0 - 0.5) * self.res:
                break
            # Keep the rays that neither hit nor ran off their own end.
            keep = ~any_hit & valid[:, -1]
            ids, dx, dy, major = ids[keep], dx[keep], dy[keep], major[keep]
            minor_f, half, major_f = minor_f[keep], half[keep], major_f[keep]
            step_major, step_minor = step_major[keep], step_minor[keep]
        if best_ray < 0:
            return None
        return best, best_ray


_FAN_TABLES: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
# Past this reach (cells) a fan table, (2 r + 1)^2 (r + 1) indices, costs more than walking
# the rays: a sensor range of the map's diagonal would need 540 MB and 7 s to build.
FAN_TABLE_REACH = 64


class RayFan:
    """The cells (flat indices into the padded grid) of a fan of rays walked from one
    position, with each ray's first blocked cell."""

    def __init__(self, p, idx, valid, blocked, grid: GridLookup):
        self.p = p
        self.idx = idx
        self.grid = grid
        self.has_hit = blocked.any(axis=1)
        # Index of the first blocked cell; rays without a hit run to their end.
        self.first = np.where(self.has_hit, blocked.argmax(axis=1), valid.sum(axis=1))

    def scanned(self) -> np.ndarray:
        """Flat indices of the cells from the start up to, excluding, the first blocked
        cell of each ray."""
        k = np.arange(self.idx.shape[1])[None, :]
        return self.idx[k < self.first[:, None]]

    def closest_hit(self, r_max: float) -> tuple[float, int] | None:
        """(distance, ray index) of the nearest first-hit cell centre closer than r_max."""
        if not self.has_hit.any():
            return None
        rays = np.flatnonzero(self.has_hit)
        flat = self.idx[rays, self.first[rays]]
        g = self.grid
        cy, cx = np.divmod(flat, g._stride)
        px = (cx - g.PAD + 0.5) * g.res + g.mapmin[0]
        py = (cy - g.PAD + 0.5) * g.res + g.mapmin[1]
        ex, ey = px - self.p[0], py - self.p[1]
        d = np.sqrt(ex * ex + ey * ey)  # one formulation with the kernels
        i = int(np.argmin(d))  # argmin returns the first of equal minima, as the scan does
        if d[i] < r_max:
            return float(d[i]), int(rays[i])
        return None
