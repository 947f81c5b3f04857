"""Occupancy maps: obstacle libraries and the random quadrant maps of coco66/ttenv
`ttenv/maps/dynamic_map.py` (`DynamicMap.generate_map`; paper Sec. V-B, "Map")."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from pathlib import Path

import numpy as np
from scipy.ndimage import maximum_filter

MAP_CELLS = 181
MAP_RES = 0.4
MAP_ORIGIN = (0.0, 0.0)
# Quadrant centres as (row = y cell, col = x cell).
QUADRANT_CENTERS = ((45, 45), (45, 135), (135, 45), (135, 135))
# The 20 multiples of 18 degrees in [-180, 180).
ROTATIONS_DEG = tuple(range(-180, 180, 18))
MAX_OBSTACLE_CELLS = 50
BUILTIN_MAPS = ("dynamic", "unseen", "novel", "empty")
# novel: six shapes of this project, in no training library (generalization tests only)
_BUILTIN_LIBRARY_DIR = {"dynamic": "train", "unseen": "unseen", "novel": "novel"}


def _read_grid(path: Path) -> np.ndarray:
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"obstacle file {path} is not valid JSON: {e}") from None
    if not isinstance(data, dict) or "grid" not in data:
        raise ValueError(f"obstacle file {path} has no 'grid' key (a list of 0/1 rows)")
    rows = data["grid"]
    if not (
        isinstance(rows, list)
        and rows
        and all(isinstance(r, list) and len(r) == len(rows[0]) for r in rows)
    ):
        raise ValueError(
            f"obstacle file {path}: 'grid' must be a non-empty list of rows of equal length"
        )
    try:
        grid = np.asarray(rows, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"obstacle file {path}: 'grid' values must be 0 or 1") from None
    if grid.ndim != 2 or grid.size == 0:
        raise ValueError(f"obstacle file {path}: 'grid' must be a non-empty 2-D list of rows")
    if grid.shape[0] > MAX_OBSTACLE_CELLS or grid.shape[1] > MAX_OBSTACLE_CELLS:
        raise ValueError(
            f"obstacle file {path}: grid is {grid.shape[0]}x{grid.shape[1]} cells, "
            f"at most {MAX_OBSTACLE_CELLS}x{MAX_OBSTACLE_CELLS} is allowed"
        )
    if not np.isin(grid, (0.0, 1.0)).all():
        raise ValueError(f"obstacle file {path}: 'grid' values must be 0 or 1")
    return grid


@dataclass(frozen=True)
class ObstacleLibrary:
    """An ordered set of obstacle canvases (row -> map y, column -> map x)."""

    name: str
    grids: tuple[np.ndarray, ...]
    _rotated: dict = field(default_factory=dict, compare=False, repr=False)

    def __len__(self) -> int:
        return len(self.grids)

    def footprint(self, index: int, angle_deg: float) -> np.ndarray:
        """Obstacle ``index`` rotated by ``angle_deg``, cached: resets only paste arrays."""
        key = (index, float(angle_deg))
        out = self._rotated.get(key)
        if out is None:
            out = rotate_footprint(self.grids[index], angle_deg)
            self._rotated[key] = out
        return out

    @classmethod
    def from_folder(cls, folder: str | Path, name: str | None = None) -> ObstacleLibrary:
        """Load every ``*.json`` in ``folder`` in sorted file-name order."""
        folder = Path(folder)
        if not folder.is_dir():
            raise ValueError(f"obstacle folder {str(folder)!r} does not exist")
        files = sorted(folder.glob("*.json"))
        if not files:
            raise ValueError(f"obstacle folder {folder} holds no *.json files")
        return cls(name or str(folder), tuple(_read_grid(f) for f in files))


@cache
def builtin_library(name: str) -> ObstacleLibrary:
    """A shipped obstacle library: training ('dynamic'), unseen ('unseen') or novel."""
    sub = _BUILTIN_LIBRARY_DIR[name]
    folder = resources.files("attn_cli") / "data" / "obstacles" / sub
    return ObstacleLibrary.from_folder(Path(str(folder)), name=name)


def load_library(map_name: str) -> ObstacleLibrary | None:
    """The obstacle library for a map name; None for 'empty'."""
    if map_name == "empty":
        return None
    if map_name in _BUILTIN_LIBRARY_DIR:
        return builtin_library(map_name)
    if not Path(map_name).is_dir():
        raise ValueError(
            f"map={map_name!r} is neither a built-in map {list(BUILTIN_MAPS)} "
            "nor a folder of obstacle JSON files"
        )
    return ObstacleLibrary.from_folder(map_name)


def rotate_footprint(grid: np.ndarray, angle_deg: float) -> np.ndarray:
    """Rotate a canvas as the reference does: skimage bilinear, resize=True, any nonzero = 1.

    The interpolation slightly dilates the shape, which is part of the reference footprints.
    """
    from skimage.transform import rotate

    h, w = grid.shape
    center = (w // 2 - 1, h // 2 - 1)  # (24, 24) for the 50x50 canvases, as in the reference
    rotated = rotate(grid.astype(np.float64), angle_deg, resize=True, center=center)
    return rotated != 0.0


def compose_map(
    library: ObstacleLibrary | None,
    indices: tuple[int, ...] | list[int],
    rotations_deg: tuple[float, ...] | list[float],
    cells: int = MAP_CELLS,
) -> np.ndarray:
    """The occupancy grid [cy, cx] with obstacle ``indices[k]`` rotated by ``rotations_deg[k]``
    centred on quadrant k, plus border walls. An index of -1 leaves that quadrant empty."""
    occ = np.zeros((cells, cells), dtype=bool)
    if library is None and any(int(i) != -1 for i in indices):
        raise ValueError(
            f"obstacle indices {list(indices)} given for a map without an obstacle library "
            "(empty): use -1 for every quadrant"
        )
    if library is not None:
        if len(indices) != 4 or len(rotations_deg) != 4:
            raise ValueError(
                f"an episode map needs 4 obstacle indices and 4 rotations, got "
                f"{len(indices)} and {len(rotations_deg)}"
            )
        for k, (idx, ang) in enumerate(zip(indices, rotations_deg, strict=True)):
            idx = int(idx)
            if idx == -1:
                continue
            if not 0 <= idx < len(library):
                raise ValueError(
                    f"obstacle index {idx} is out of range for library '{library.name}' "
                    f"with {len(library)} obstacles (valid: 0..{len(library) - 1}, or -1)"
                )
            fp = library.footprint(idx, float(ang))
            s_r, s_c = fp.shape
            r0 = QUADRANT_CENTERS[k][0] - s_r // 2
            c0 = QUADRANT_CENTERS[k][1] - s_c // 2
            occ[r0 : r0 + s_r, c0 : c0 + s_c] |= fp
    occ[0, :] = occ[-1, :] = True
    occ[:, 0] = occ[:, -1] = True
    return occ


def sample_map_layout(
    library: ObstacleLibrary | None, rng: np.random.Generator
) -> tuple[list[int], list[float]]:
    """4 distinct obstacle indices and rotations in multiples of 18 degrees."""
    if library is None:
        return [-1, -1, -1, -1], [0.0, 0.0, 0.0, 0.0]
    idx = rng.choice(len(library), size=4, replace=False)
    rot = rng.choice(np.asarray(ROTATIONS_DEG, dtype=np.float64), size=4)
    return [int(i) for i in idx], [float(r) for r in rot]


def layout_collision_grid(
    library: ObstacleLibrary | None,
    indices: tuple[int, ...] | list[int],
    rotations_deg: tuple[float, ...] | list[float],
    margin: float,
    res: float,
    window: str,
    cells: int = MAP_CELLS,
) -> np.ndarray:
    """``collision_grid(compose_map(library, indices, rotations_deg, cells), ...)``, from
    cached pieces: a dilation of a union is the union of the dilations, so the grid is the
    border walls' dilation or-ed with each placed obstacle's, each computed once per
    (obstacle, rotation). Near the grid's edge the full filter reads the walls' extension
    (blocked), which the walls' own dilation holds. Resets then paste four arrays."""
    out = _border_collision(cells, float(margin), float(res), window).copy()
    if library is None:
        return out
    for k, (idx, ang) in enumerate(zip(indices, rotations_deg, strict=True)):
        if int(idx) == -1:
            continue
        dil, pad = _obstacle_collision(library, int(idx), float(ang), float(margin), res, window)
        fp_r, fp_c = library.footprint(int(idx), float(ang)).shape
        r0 = QUADRANT_CENTERS[k][0] - fp_r // 2 - pad
        c0 = QUADRANT_CENTERS[k][1] - fp_c // 2 - pad
        rs, cs = max(r0, 0), max(c0, 0)
        re, ce = min(r0 + dil.shape[0], cells), min(c0 + dil.shape[1], cells)
        out[rs:re, cs:ce] |= dil[rs - r0 : re - r0, cs - c0 : ce - c0]
    return out


@cache
def _border_collision(cells: int, margin: float, res: float, window: str) -> np.ndarray:
    walls = compose_map(None, [-1] * 4, [0.0] * 4, cells)
    return collision_grid(walls, margin, res, window)


def _obstacle_collision(
    library: ObstacleLibrary, index: int, angle: float, margin: float, res: float, window: str
) -> tuple[np.ndarray, int]:
    """One placed obstacle's collision cells, on its canvas padded by the filter's reach."""
    key = ("collision", index, angle, margin, res, window)
    hit = library._rotated.get(key)
    if hit is None:
        fp = library.footprint(index, angle)
        pad = int(np.ceil(margin / res - 1e-9)) + 1
        canvas = np.zeros((fp.shape[0] + 2 * pad, fp.shape[1] + 2 * pad), dtype=bool)
        canvas[pad:-pad, pad:-pad] = fp
        hit = (collision_grid(canvas, margin, res, window, mode="constant"), pad)
        library._rotated[key] = hit
    return hit


def collision_grid(
    occ: np.ndarray, margin: float, res: float, window: str, mode: str = "nearest"
) -> np.ndarray:
    """Per cell: does a point in this cell collide with an obstacle (coco66/ttenv
    `ttenv/maps/map_utils.py`, `GridMap.is_collision`)?

    ``window='reference'``: any occupied cell in the asymmetric window c-n .. c+n-1 per axis,
    n = ceil(margin / res) (0.8 m clearance towards +x/+y, 1.2 m towards -x/-y).
    ``window='disc'``: any occupied cell whose centre lies within margin + res/2 of this
    cell's centre (symmetric).
    """
    n = int(np.ceil(margin / res - 1e-9))
    if window == "reference":
        # size 2n, offsets -n..n-1: scipy centres an even window at index n (origin 0).
        return maximum_filter(occ, size=2 * n, mode=mode)
    if window == "disc":
        r = np.arange(-n, n + 1)
        fp = (r[:, None] ** 2 + r[None, :] ** 2) * res**2 <= (margin + res / 2) ** 2
        return maximum_filter(occ, footprint=fp, mode=mode)
    raise ValueError(f"collision_window={window!r} is not one of ['reference', 'disc']")
