"""``attn/TargetTracking-v0`` batched: N environments as arrays, stepped in one compiled call.

    envs = gymnasium.make_vec("attn/TargetTracking-v0", num_envs=64,
                              vectorization_mode="vector_entry_point", map="dynamic")
    obs, info = envs.reset(seed=0)              # environment i is seeded 0 + i
    obs, reward, terminated, truncated, info = envs.step(actions)   # actions: (64,) ints

Environment i reproduces ``gymnasium.make("attn/TargetTracking-v0", **same kwargs)`` reset with
seed s + i and given the same actions, across autoresets: the same poses, collisions, flags
and local maps, features, beliefs and rewards to the last bit. Each environment slot keeps a
:class:`TargetTrackingEnv` for what happens once per episode (drawing the map, the poses and
the beliefs, from that environment's own generator), and the per-step simulation runs in
:func:`attn_cli.env.kernels.step_batch` on the batch's arrays, drawing from the same
generators.

Gymnasium's contract: same-step autoreset (``metadata["autoreset_mode"]``): when an episode
ends, ``info["final_obs"]`` (an object array, ``None`` for the others) and ``info["final_info"]``
hold its last observation and info, and the returned observation is the next episode's first.
Observations and infos are batched with the single environment's keys; each info key ``k``
has its mask ``_k``.

``reset(options=...)`` takes

- a mapping of episode parameters (or ``episode``) for every environment,
- a sequence of ``num_envs`` such mappings (``None``: the defaults), one per environment,
- a mapping ``{"reset_mask": (N,) bools, "per_env": [...] or parameters...}``: only the
  masked environments are reset (the others keep their state and observation).

``autoreset_mode="disabled"`` leaves ended episodes alone (no final_obs); they must be reset
before the next step (evaluation runs one batch of fixed episodes this way).

``autoreset_options``: ``None`` (the constructor's defaults) or a callable ``f(i) -> mapping``
giving the options of environment i's next automatic reset (e.g. a mix of task starts).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numba.typed import List

from attn_cli.env import kernels as K
from attn_cli.env.geodesic import GeodesicScratch, distances_batch
from attn_cli.env.maps import MAP_CELLS, MAP_RES, compose_map
from attn_cli.env.numerics import exp_array
from attn_cli.env.tracking_env import RESET_OPTION_KEYS, TargetTrackingEnv

INFO_KEYS = (
    "observed",
    "discovered",
    "logdet_pred",
    "logdet_post",
    "collision",
    "num_collisions",
    "agent_pose",
    "target_states",
    "belief_mean",
    "belief_cov",
    "mean_nlogdetcov",
    "std_nlogdetcov",
    "new_cells",
)
BATCH_OPTION_KEYS = ("reset_mask", "per_env")


# The obstacle-distance pieces of _layout_free, per (quadrant, footprint), shared by every
# batched env of the process: each costs 0.3 ms once (at most 4 x 8 x 20 of 33 KB for a
# library of 8 obstacles in 20 rotations), and a reset then pastes four.
_FREE_PIECES: dict[tuple[int, tuple[int, ...], bytes], np.ndarray] = {}


def _free_piece(library, k: int, idx: int, ang: float) -> np.ndarray:
    """The ringed chessboard distance to the border walls and obstacle ``idx`` of ``library``
    rotated by ``ang`` in quadrant k (idx -1: the walls alone)."""
    fp = np.zeros((0, 0), dtype=bool) if idx == -1 else library.footprint(idx, ang)
    key = (k if idx != -1 else -1, fp.shape, fp.tobytes())
    piece = _FREE_PIECES.get(key)
    if piece is None:
        indices, rotations = [-1] * 4, [0.0] * 4
        indices[k], rotations[k] = idx, ang
        occ = compose_map(library if idx != -1 else None, indices, rotations, MAP_CELLS)
        scan = np.full((MAP_CELLS + 2, MAP_CELLS + 2), K.BLOCKED, dtype=np.int8)
        scan[1:-1, 1:-1] = np.where(occ, K.BLOCKED, K.NEVER)
        piece = np.zeros(scan.shape, dtype=np.uint8)
        K.chessboard_distance(scan, piece)
        _FREE_PIECES[key] = piece
    return piece


def fill_distance_pieces(library) -> int:
    """Compute now every obstacle-distance piece that ``library``'s maps can need (a run
    fills them as its resets need them: benchmarks fill them first). Returns their count."""
    from attn_cli.env.maps import ROTATIONS_DEG

    for k in range(4):
        for idx in range(len(library)):
            for ang in ROTATIONS_DEG:
                _free_piece(library, k, idx, float(ang))
    return 4 * len(library) * len(ROTATIONS_DEG)


def _num_envs(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise ValueError(f"num_envs={value!r} must be an integer >= 1")
    return int(value)


class TargetTrackingVectorEnv(VectorEnv):
    """N target-tracking environments in one set of arrays (see the module docstring).

    Takes every constructor argument of :class:`TargetTrackingEnv`, plus ``num_envs``,
    ``copy`` (return copies of the observation arrays, default True, as Gymnasium's vector
    envs) and ``render_env`` (which environment ``render()`` draws, default 0).
    """

    metadata = {
        "autoreset_mode": AutoresetMode.SAME_STEP,
        "render_modes": ["rgb_array"],
        "render_fps": TargetTrackingEnv.metadata["render_fps"],
    }

    def __init__(
        self,
        num_envs: int = 1,
        *,
        copy: bool = True,
        autoreset_mode: AutoresetMode | str = AutoresetMode.SAME_STEP,
        render_mode: str | None = None,
        render_env: int = 0,
        threads: int = 1,
        **env_kwargs: Any,
    ):
        n_envs = _num_envs(num_envs)
        modes = (AutoresetMode.SAME_STEP, AutoresetMode.DISABLED)
        spelled = {k: m for m in modes for k in (m, m.value.lower(), m.name.lower())}
        key = autoreset_mode.lower() if isinstance(autoreset_mode, str) else autoreset_mode
        mode = spelled.get(key)
        if mode not in modes:
            raise ValueError(
                f"autoreset_mode={autoreset_mode!r} is not one of {[m.name.lower() for m in modes]}"
            )
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode={render_mode!r}: the batched env renders one environment as "
                f"{self.metadata['render_modes']}; for 'human', use the single env"
            )
        if (
            isinstance(render_env, bool)
            or not isinstance(render_env, int | np.integer)
            or not (0 <= render_env < n_envs)
        ):
            raise ValueError(f"render_env={render_env!r} must be an integer in [0, {n_envs})")
        if isinstance(threads, bool) or not isinstance(threads, int | np.integer) or threads < 1:
            raise ValueError(f"threads={threads!r} must be an integer >= 1")
        self.threads = int(threads)
        self.num_envs = n_envs
        self.copy = bool(copy)
        self.render_mode = render_mode
        self.render_env = int(render_env)
        # One single env per slot: its constructor validates every argument, and it draws each
        # episode's start from its own generator.
        self.envs = [TargetTrackingEnv(**env_kwargs) for _ in range(n_envs)]
        e0 = self.envs[0]
        self.spec = None
        self.single_observation_space = e0.observation_space
        self.single_action_space = e0.action_space
        self.observation_space = batch_space(e0.observation_space, n_envs)
        self.action_space = batch_space(e0.action_space, n_envs)
        self.autoreset_options: Callable[[int], Mapping[str, Any] | None] | None = None
        self._allocate(e0)
        self._started = False

    # ------------------------------------------------------------------ state ---------------
    def _allocate(self, e0: TargetTrackingEnv) -> None:
        n, m = self.num_envs, e0.num_targets
        cells = (n, MAP_CELLS, MAP_CELLS)
        self.agent = np.zeros((n, 3))
        self.targets = np.zeros((n, m, 4))
        self.belief_mean = np.zeros((n, m, 4))
        self.belief_cov = np.zeros((n, m, 4, 4))
        self.discovered = np.zeros((n, m), dtype=bool)
        self.num_collisions = np.zeros(n, dtype=np.int64)
        self.t = np.zeros(n, dtype=np.int64)
        self._paths = np.zeros((n, m, 1, 4))
        self._path_len = np.zeros((n, m), dtype=np.int64)
        self._path_idx = np.zeros((n, m), dtype=np.int64)
        self._far_ray = np.zeros((n, m), dtype=np.int64)
        # Per cell: the map and the step it was last scanned in one grid (kernels.BLOCKED,
        # kernels.NEVER, else the step): lambda = exp(L_now - L[step]), the single env's
        # exp(L - stamp); the chessboard distance to an obstacle (0: blocked); the collision
        # grid; the scans without an observed target (with scan's ring, so that the sensor
        # fan walks both on one flat index).
        # The narrowest integers that hold them: the grids of all N envs are read every step,
        # and past N = 16 they no longer fit the caches: each halving of a grid's bytes made
        # the step about a quarter cheaper at N = 64. Steps and counts are at most the
        # episode length (int8 and uint8 at the default 100 steps); distances at most half
        # the map.
        ringed = (n, MAP_CELLS + 2, MAP_CELLS + 2)  # kernels: a ring of blocked cells
        length = e0.episode_length + 1
        steps = next(t for t in (np.int8, np.int16, np.int32) if length <= np.iinfo(t).max)
        counts = next(t for t in (np.uint8, np.uint16, np.int32) if length <= np.iinfo(t).max)
        self._scan = np.full(ringed, K.BLOCKED, dtype=steps)
        self._free = np.zeros(ringed, dtype=np.uint8)
        self._col = np.ones(cells, dtype=bool)
        self._count = np.zeros(ringed, dtype=counts)
        self._lhist = np.zeros((n, e0.episode_length + 1))
        self._chol_w = np.zeros((n, 4, 4))
        self._w_b = np.zeros((n, 4, 4))
        self._nu_max = np.zeros(n)
        self._blo = np.zeros((n, 4))
        self._bhi = np.zeros((n, 4))
        self._rng_objects = [e.np_random for e in self.envs]
        self._rngs = List(self._rng_objects)
        self._maps = np.zeros((n, 5, e0.im_size, e0.im_size), dtype=np.float32)
        self._feats = np.zeros((n, 6 * m + 2), dtype=np.float32)
        self._reward = np.zeros(n)
        self._observed = np.zeros((n, m), dtype=bool)
        self._ld_pred = np.zeros((n, m))
        self._ld_post = np.zeros((n, m))
        self._collision = np.zeros(n, dtype=bool)
        self._new_cells = np.zeros(n, dtype=np.int64)
        # info["geodesic_to_belief"] (geodesic_info=True): attn_cli.env.geodesic
        self.info_keys = INFO_KEYS + (("geodesic_to_belief",) if e0.geodesic_info else ())
        self._geo = GeodesicScratch(ringed[1:]) if e0.geodesic_info else None
        self._geodesic = np.zeros(n)
        self._all = np.arange(n, dtype=np.int64)
        self._actions = np.ascontiguousarray(e0.actions)
        self._a = np.ascontiguousarray(e0.A)
        self._r = np.ascontiguousarray(e0.R)
        self._sensor_fan = np.stack([e0.sensor_fan, np.cos(e0.sensor_fan), np.sin(e0.sensor_fan)])
        self._full_fan = np.stack([e0.full_fan, np.cos(e0.full_fan), np.sin(e0.full_fan)])
        self._lat, self._fwd = e0._patch_lat, e0._patch_fwd
        cf = np.zeros(K.NUM_CONSTANTS)
        cf[K.C_TAU], cf[K.C_RANGE], cf[K.C_HALF_FOV] = e0.tau, e0.sensor_range, e0.fov / 2
        cf[K.C_MARGIN], cf[K.C_TMARGIN], cf[K.C_NU_BAR] = (
            e0.margin,
            e0.target_margin,
            e0.zeta_nu_bar,
        )
        cf[K.C_CMEAN], cf[K.C_CSTD] = e0.reward_c_mean, e0.reward_c_std
        cf[K.C_PENALTY] = e0.collision_penalty
        cf[K.C_LOGDECAY] = np.log(e0.visit_decay_base)
        cf[K.C_RES] = MAP_RES
        cf[K.C_REPULSION] = float(e0.target_repulsion)
        sd = np.sqrt(np.diag(e0.R))
        cf[K.C_SD_R], cf[K.C_SD_B] = sd[0], sd[1]
        self._cf = cf
        self._bounds_set = False
        # Local-map scratch: one for the serial kernel, one per env for the threaded one.
        self._cells = np.zeros(self._lat.shape, dtype=np.int64)
        self._box = np.zeros(self._lat.shape, dtype=bool)
        if self.threads > 1:
            self._cells_each = np.zeros((n, *self._lat.shape), dtype=np.int64)
            self._box_each = np.zeros((n, *self._lat.shape), dtype=bool)
        self._pack()

    def _load(self, i: int) -> None:
        """Copy environment i's new episode from its single env into the arrays."""
        e = self.envs[i]
        if not self._bounds_set:  # the map box is the same for every map
            cf = self._cf
            cf[K.C_MIN0], cf[K.C_MIN1] = e.grid.mapmin
            cf[K.C_MAX0], cf[K.C_MAX1] = e.grid.mapmax
            cf[K.C_LO0], cf[K.C_LO1] = e._lo
            cf[K.C_HI0], cf[K.C_HI1] = e._hi
            self._bounds_set = True
        if e.np_random is not self._rng_objects[i]:  # a typed List's store costs 0.1 ms
            self._rngs[i] = self._rng_objects[i] = e.np_random
        self.agent[i] = e.agent
        self.targets[i] = e.targets
        self.belief_mean[i] = e.belief_mean
        self.belief_cov[i] = e.belief_cov
        self.discovered[i] = e.discovered
        self.num_collisions[i] = 0
        self.t[i] = 0
        self._scan[i, 1:-1, 1:-1] = np.where(e.grid.occ, K.BLOCKED, K.NEVER)
        self._layout_free(e, self._free[i])
        self._col[i] = e._col
        self._count[i] = 0
        self._lhist[i] = 0.0
        self._chol_w[i] = e._chol_w
        self._w_b[i] = e.W_b
        self._nu_max[i] = e.nu_max
        self._blo[i] = e._belief_lo
        self._bhi[i] = e._belief_hi
        self._path_idx[i] = 0
        if e.target_paths is None:
            self._path_len[i] = 0
        else:
            length = e.target_paths.shape[1]
            if length > self._paths.shape[2]:
                grown = np.zeros((*self._paths.shape[:2], length, 4))
                grown[:, :, : self._paths.shape[2]] = self._paths
                self._paths = grown
                self._pack()
            self._paths[i, :, :length] = e.target_paths
            self._path_len[i] = length

    def _layout_free(self, e: TargetTrackingEnv, out: np.ndarray) -> None:
        """``out`` (ringed): K.chessboard_distance of e's map, from cached pieces. The distance
        to a union is the minimum of the distances to its parts: here the minimum over the
        quadrants of the distance to that quadrant's obstacle and the border walls. A reset
        then takes a minimum of four arrays instead of the 0.2 ms transform of the whole map
        (a test checks the two agree)."""
        pieces = []
        for k, (idx, ang) in enumerate(zip(e.obstacle_indices, e.obstacle_rotations, strict=True)):
            if idx != -1:
                pieces.append(_free_piece(e.library, k, idx, ang))
        if not pieces:
            pieces.append(_free_piece(None, 0, -1, 0.0))  # the walls alone
        np.copyto(out, pieces[0])
        for p in pieces[1:]:
            np.minimum(out, p, out=out)

    def _pack(self) -> None:
        """The kernels' argument tuples (attn_cli.env.kernels: grids, ep, model, out)."""
        self._grids = (self._scan, self._free, self._col, self._count)
        self._ep = (
            self.agent,
            self.targets,
            self.belief_mean,
            self.belief_cov,
            self.discovered,
            self.num_collisions,
            self.t,
            self._lhist,
            self._paths,
            self._path_len,
            self._path_idx,
            self._chol_w,
            self._w_b,
            self._nu_max,
            self._blo,
            self._bhi,
            self._far_ray,
        )
        self._model = (
            self._actions,
            self._a,
            self._r,
            self._sensor_fan,
            self._full_fan,
            self._lat,
            self._fwd,
            self._cf,
        )
        self._out = (
            self._maps,
            self._feats,
            self._reward,
            self._observed,
            self._ld_pred,
            self._ld_post,
            self._collision,
            self._new_cells,
        )

    def _sync_rngs(self) -> None:
        """Follow a slot env whose generator object was replaced (a restored checkpoint)."""
        objects = [e._np_random for e in self.envs]
        if objects != self._rng_objects:  # identity first: one C-level pass when none changed
            for i, g in enumerate(objects):
                if g is not self._rng_objects[i]:
                    self._rngs[i] = self._rng_objects[i] = self.envs[i].np_random

    def _observe(self, envs: np.ndarray) -> None:
        self._sync_rngs()
        K.observe_reset(
            envs, self._grids, self._ep, self._model, self._out, self._rngs, self._cells, self._box
        )
        self._geodesic_of(envs)

    def _geodesic_of(self, envs: np.ndarray) -> None:
        """info["geodesic_to_belief"] of the environments ``envs`` (with geodesic_info)."""
        if self._geo is None:
            return
        g, m = self._geo, self.belief_mean.shape[1]
        origin = self._cf[[K.C_MIN0, K.C_MIN1]]
        stamp = g.take(len(envs) * m)
        distances_batch(
            self._free, self.agent, self.belief_mean, origin, MAP_RES, envs, g.seen, stamp,
            g.queue, self._geodesic,
        )  # fmt: skip

    # ------------------------------------------------------------------ options -------------
    def _split_options(self, options: Any) -> tuple[np.ndarray, list[Mapping[str, Any] | None]]:
        """(reset mask, per-environment options) from ``reset(options=...)``, validated."""
        n = self.num_envs
        mask = np.ones(n, dtype=bool)
        if options is None:
            return mask, [None] * n
        if isinstance(options, Mapping):
            options = dict(options)
            if "reset_mask" in options:
                raw = np.asarray(options.pop("reset_mask"))
                if raw.dtype != bool or raw.shape != (n,):
                    raise ValueError(
                        f"options['reset_mask'] must be {n} booleans (num_envs={n}), "
                        f"got {raw.dtype} of shape {raw.shape}"
                    )
                mask = raw.copy()
            if "per_env" in options:
                per = options.pop("per_env")
                if options:
                    raise ValueError(
                        f"options: give 'per_env' or episode parameters, not both "
                        f"(also given: {sorted(options)})"
                    )
                return mask, self._per_env(per, "options['per_env']")
            self._check_keys(options, "options")
            return mask, [options or None] * n
        return mask, self._per_env(options, "options")

    def _per_env(self, per: Any, name: str) -> list[Mapping[str, Any] | None]:
        n = self.num_envs
        if isinstance(per, str | bytes) or not isinstance(per, Sequence):
            raise ValueError(
                f"{name} must be a mapping or a sequence of {n} mappings, got {type(per).__name__}"
            )
        if len(per) != n:
            raise ValueError(f"{name} has {len(per)} entries; num_envs={n} needs one per env")
        out = []
        for i, o in enumerate(per):
            if o is not None and not isinstance(o, Mapping):
                raise ValueError(f"{name}[{i}] must be a mapping or None, got {type(o).__name__}")
            self._check_keys(o or {}, f"{name}[{i}]")
            out.append(o)
        return out

    @staticmethod
    def _check_keys(options: Mapping[str, Any], name: str) -> None:
        unknown = sorted(set(options) - set(RESET_OPTION_KEYS))
        if unknown:
            raise ValueError(
                f"{name}: unknown key(s) {unknown}; valid: {list(RESET_OPTION_KEYS)} "
                f"(and, for all envs at once, {list(BATCH_OPTION_KEYS)})"
            )

    def _seeds(self, seed: Any) -> list[int | None]:
        n = self.num_envs
        if seed is None:
            return [None] * n
        if isinstance(seed, int | np.integer) and not isinstance(seed, bool):
            return [int(seed) + i for i in range(n)]
        if isinstance(seed, Sequence) and len(seed) == n:
            return [None if s is None else int(s) for s in seed]
        raise ValueError(f"seed={seed!r} must be None, an integer or a list of {n} integers")

    # ------------------------------------------------------------------ API -----------------
    def reset(self, *, seed: Any = None, options: Any = None):
        """Reset every environment (or the masked ones); environment i gets seed + i."""
        seeds = self._seeds(seed)
        mask, per = self._split_options(options)
        if not self._started and not mask.all():
            raise ValueError("options['reset_mask']: the first reset must reset every env")
        idx = np.flatnonzero(mask)
        for i in idx:
            self.envs[i]._begin_episode(seeds[i], per[i])
            self._load(int(i))
        self._observe(idx.astype(np.int64))
        self._started = True
        self._episode_start(idx)
        return self._obs(), self._info()

    def step(self, actions):
        if not self._started:
            raise gym.error.ResetNeeded("call reset() before step()")
        a = np.asarray(actions)
        if a.shape != (self.num_envs,) or a.dtype.kind not in "iu":
            raise ValueError(
                f"actions must be {self.num_envs} integers in [0, {len(self._actions)}), got "
                f"{a.dtype} of shape {a.shape}"
            )
        if a.size and (a.min() < 0 or a.max() >= len(self._actions)):
            raise ValueError(f"actions must be in [0, {len(self._actions)}), got {a.tolist()}")
        if (self.t >= self.envs[0].episode_length).any():  # only without autoreset
            ended = np.flatnonzero(self.t >= self.envs[0].episode_length).tolist()
            raise gym.error.ResetNeeded(f"environments {ended} ended: reset them (reset_mask)")
        self._sync_rngs()
        if self.threads > 1:
            import numba

            threads = numba.get_num_threads()
            numba.set_num_threads(min(self.threads, numba.config.NUMBA_NUM_THREADS))
            K.step_batch_threads(
                a.astype(np.int64),
                self._grids,
                self._ep,
                self._model,
                self._out,
                self._rngs,
                self._cells_each,
                self._box_each,
            )
            numba.set_num_threads(threads)
        else:
            K.step_batch(
                a.astype(np.int64),
                self._grids,
                self._ep,
                self._model,
                self._out,
                self._rngs,
                self._cells,
                self._box,
            )
        self._geodesic_of(self._all)
        self._record_render_path()
        reward = self._reward.copy()
        truncated = self.t >= self.envs[0].episode_length
        terminated = np.zeros(self.num_envs, dtype=bool)
        info = self._info()
        done = np.flatnonzero(truncated)
        if done.size and self.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP:
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in done:
                final_obs[i] = {"maps": self._maps[i].copy(), "features": self._feats[i].copy()}
            final_info = {}
            for k in self.info_keys:
                arr = np.zeros_like(info[k])
                arr[done] = info[k][done]
                final_info[k], final_info[f"_{k}"] = arr, truncated.copy()
            info["final_obs"], info["_final_obs"] = final_obs, truncated.copy()
            info["final_info"], info["_final_info"] = final_info, truncated.copy()
            for i in done:
                opts = None if self.autoreset_options is None else self.autoreset_options(int(i))
                self.envs[i]._begin_episode(None, opts)
                self._load(int(i))
            self._observe(done.astype(np.int64))
            self._episode_start(done)
            fresh = self._info()
            for k in self.info_keys:
                info[k][done] = fresh[k][done]
        return self._obs(), reward, terminated, truncated, info

    def _obs(self) -> dict[str, np.ndarray]:
        if self.copy:
            return {"maps": self._maps.copy(), "features": self._feats.copy()}
        return {"maps": self._maps, "features": self._feats}

    def _info(self) -> dict[str, Any]:
        ld = self._ld_post
        m = ld.shape[1]
        ld_mean = ld.mean(axis=1) if m > 1 else ld[:, 0].copy()
        ld_std = ld.std(axis=1) if m > 1 else np.zeros(self.num_envs)
        info = {
            "observed": self._observed.copy(),
            "discovered": self.discovered.copy(),
            "logdet_pred": self._ld_pred.copy(),
            "logdet_post": ld.copy(),
            "collision": self._collision.copy(),
            "num_collisions": self.num_collisions.copy(),
            "agent_pose": self.agent.copy(),
            "target_states": self.targets.copy(),
            "belief_mean": self.belief_mean.copy(),
            "belief_cov": self.belief_cov.copy(),
            "mean_nlogdetcov": -ld_mean,
            "std_nlogdetcov": -ld_std,
            "new_cells": self._new_cells.copy(),
        }
        if self._geo is not None:
            info["geodesic_to_belief"] = self._geodesic.copy()
        every = np.ones(self.num_envs, dtype=bool)
        for k in self.info_keys:
            info[f"_{k}"] = every
        return info

    # ------------------------------------------------------------------ views ---------------
    def visit_freq(self, i: int) -> np.ndarray:
        """Environment i's visit-frequency map lambda, indexed [cy, cx]."""
        stamp = self._scan[i, 1:-1, 1:-1]
        lam = exp_array(self._lhist[i, self.t[i]] - self._lhist[i][np.maximum(stamp, 0)])
        return np.where(stamp < 0, 0.0, lam)

    def visit_count(self, i: int) -> np.ndarray:
        """Environment i's per-cell count of scans without an observed target."""
        return self._count[i, 1:-1, 1:-1].astype(np.int64)

    def _episode_start(self, idx: np.ndarray) -> None:
        if self.render_mode is not None and self.render_env in set(idx.tolist()):
            e = self.envs[self.render_env]
            e.agent_path = [self.agent[self.render_env, :2].copy()]
            e.target_path = [self.targets[self.render_env, :, :2].copy()]

    def _record_render_path(self) -> None:
        if self.render_mode is not None:
            i = self.render_env
            e = self.envs[i]
            e.agent_path.append(self.agent[i, :2].copy())
            e.target_path.append(self.targets[i, :, :2].copy())

    def render(self):
        """A frame of environment ``render_env``, drawn by the single env's renderer."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode=...")
            return None
        i = self.render_env
        e = self.envs[i]
        e.render_mode = self.render_mode
        e.agent, e.targets = self.agent[i].copy(), self.targets[i].copy()
        e.belief_mean, e.belief_cov = self.belief_mean[i].copy(), self.belief_cov[i].copy()
        e.discovered = self.discovered[i].copy()
        e.num_collisions, e.t = int(self.num_collisions[i]), int(self.t[i])
        e._reward = float(self._reward[i])
        p = e.grid.PAD
        e._visit_log = float(self._lhist[i, self.t[i]])
        stamp = np.full(e.grid.blocked_padded.shape, np.inf)
        st = self._scan[i, 1:-1, 1:-1]
        stamp[p:-p, p:-p] = np.where(st < 0, np.inf, self._lhist[i][np.maximum(st, 0)])
        e._visit_stamp = stamp
        count = np.zeros(e.grid.blocked_padded.shape, dtype=np.int64)
        count[p:-p, p:-p] = self._count[i, 1:-1, 1:-1]
        e._visit_count = count
        return e.render()

    def close_extras(self, **kwargs: Any) -> None:
        for e in self.envs:
            e.close()


def make_vector_env(num_envs: int = 1, **kwargs: Any) -> TargetTrackingVectorEnv:
    """The registered ``vector_entry_point``."""
    kwargs.pop("vectorization_mode", None)
    return TargetTrackingVectorEnv(num_envs=num_envs, **kwargs)
