"""``attn/TargetTracking-v0``: a robot with a range-bearing sensor tracks moving targets.

One Gymnasium environment faithful to the reference ``TargetTracking-v5`` (coco66/ttenv
`ttenv/target_imtracking.py`, `TargetTrackingEnv5`; paper Sec. IV): the robot is an SE(2)
differential drive with 12 motion primitives, targets follow a double integrator with obstacle
repulsion, the robot keeps one Kalman filter per target, a visit-frequency map, and observes
five egocentric 25x25 local maps plus a feature vector.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from attn_cli.env import dynamics as dyn
from attn_cli.env.geodesic import GeodesicScratch, distance_to_beliefs
from attn_cli.env.geometry import PATCH_CORNERS, GridLookup, fan_angles
from attn_cli.env.kalman import kf_update, logdet, range_bearing
from attn_cli.env.maps import (
    BUILTIN_MAPS,
    MAP_CELLS,
    MAP_ORIGIN,
    MAP_RES,
    ObstacleLibrary,
    compose_map,
    layout_collision_grid,
    load_library,
    sample_map_layout,
)
from attn_cli.env.numerics import exp_array, kf_predict_into, noise_product, target_features_into
from attn_cli.env.params import KEYS as EPISODE_PARAM_KEYS
from attn_cli.env.params import EpisodeParams, _flag, check_in_range, check_integer, check_positive

MAX_DRAWS = 100  # candidate draws per belief / target before the agent is re-drawn
MAX_RESTARTS = 200  # agent re-draws before sampling gives up
# reset(options=...): any episode parameter, or an explicit episode to replay.
RESET_OPTION_KEYS = (*EPISODE_PARAM_KEYS, "episode")
EPISODE_KEYS = ("obstacles", "rotations", "agent", "beliefs", "targets", "target_paths")


# Validated ranges of the simulator's constants (the constructor refuses anything else).
MAP_DIAGONAL = math.hypot(72.4, 72.4)  # [m]: a longer sensor sees nothing more
SENSOR_SD_MIN = (1e-3, 1e-4)  # range [m], bearing [rad]: below, the Kalman update is ill-posed
INIT_COV_MAX = 1e4  # [m^2]: beyond, P0 against R exceeds float64's precision


def constructor_keys() -> list[str]:
    """Every keyword the constructor takes: the simulator's constants and the episode
    parameters."""
    import inspect

    sig = inspect.signature(TargetTrackingEnv.__init__).parameters
    named = [p for p, v in sig.items() if p != "self" and v.kind is not v.VAR_KEYWORD]
    return [*named, *EPISODE_PARAM_KEYS]


class TargetTrackingEnv(gym.Env):
    """Active target tracking in a partially known environment.

    Observation: ``Dict(maps=Box(-1, 1, (5, im, im)), features=Box((6N+2,)))`` (see README).
    Action: ``Discrete(12)``, a = 3 i + j with v = (3, 2, 1, 0)[i] m/s and
    omega = (pi/2, 0, -pi/2)[j] rad/s. Reward: 0.1 (-mean_i log det of the posterior
    covariance); a collision gives min(0, r) - 1. Episodes end by truncation after
    ``episode_length`` steps.

    Every parameter is a constructor argument. The per-episode ones are the fields of
    :class:`attn_cli.env.params.EpisodeParams` (q, q_b, nu_max, frozen, the initialisation
    ranges, blocked; defaults: the paper's single-target training setting), given as keyword
    arguments; ``reset(options=...)`` overrides them for one episode, or replays an explicit
    episode (``options={"episode": {...}}``).
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 4}

    def __init__(
        self,
        map: str = "dynamic",
        num_targets: int = 1,
        episode_length: int = 100,
        im_size: int = 25,
        sensor_range: float = 10.0,
        fov_deg: float = 120.0,
        sensor_r_sd: float = 0.2,
        sensor_b_sd: float = 0.01,
        init_cov: float = 30.0,
        margin: float = 1.0,
        target_margin: float = 1.0,
        collision_window: str = "reference",
        target_repulsion: bool = True,
        zeta_nu_bar: float = 3.5,
        reward_c_mean: float = 0.1,
        reward_c_std: float = 0.0,
        collision_penalty: float = 1.0,
        visit_decay_base: float = 0.7,
        geodesic_info: bool = False,
        render_mode: str | None = None,
        **episode: Any,
    ):
        super().__init__()
        check_integer("num_targets", num_targets, 1)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode={render_mode!r} is not one of {self.metadata['render_modes']}"
            )
        if collision_window not in ("reference", "disc"):
            raise ValueError(
                f"collision_window={collision_window!r} is not one of ['reference', 'disc']"
            )
        check_integer("episode_length", episode_length, 1)
        check_integer("im_size", im_size, 1)
        self.map_name = str(map)
        self.library: ObstacleLibrary | None = load_library(self.map_name)
        if self.library is not None and len(self.library) < 4:
            raise ValueError(
                f"map={self.map_name!r}: a random map places 4 distinct obstacles, the "
                f"library has only {len(self.library)}"
            )
        self.num_targets = int(num_targets)
        self.episode_length = int(episode_length)
        self.im_size = int(im_size)
        self.sensor_range = check_in_range("sensor_range", sensor_range, 0, MAP_DIAGONAL, True)
        self.fov = np.deg2rad(check_in_range("fov_deg", fov_deg, 0, 360, lo_open=True))
        r_sd = check_in_range("sensor_r_sd", sensor_r_sd, SENSOR_SD_MIN[0], 100.0)
        b_sd = check_in_range("sensor_b_sd", sensor_b_sd, SENSOR_SD_MIN[1], np.pi)
        self.R = np.diag([r_sd**2, b_sd**2])
        self.init_cov = check_in_range("init_cov", init_cov, 0, INIT_COV_MAX, lo_open=True)
        # margin 0 is refused: the repulsion divides by it, and the reference's margin 0
        # disabled collisions altogether (a bug fixed there on 2020-04-01).
        self.margin = check_positive("margin", margin)
        self.target_margin = check_positive("target_margin", target_margin, allow_zero=True)
        self.collision_window = collision_window
        self.target_repulsion = bool(target_repulsion)
        self.zeta_nu_bar = check_positive("zeta_nu_bar", zeta_nu_bar)
        self.reward_c_mean = check_in_range("reward_c_mean", reward_c_mean, -1e3, 1e3)
        self.reward_c_std = check_in_range("reward_c_std", reward_c_std, -1e3, 1e3)
        self.collision_penalty = check_in_range("collision_penalty", collision_penalty, -1e3, 1e3)
        # lambda decays by this base per 10 m of belief motion: above 1 it would grow.
        self.visit_decay_base = check_in_range("visit_decay_base", visit_decay_base, 0, 1, True)
        self.render_mode = render_mode
        self.geodesic_info = _flag("geodesic_info", geodesic_info)  # env.geodesic
        self._geo = GeodesicScratch((MAP_CELLS + 2,) * 2) if self.geodesic_info else None
        # Per-episode defaults (attn_cli.env.params), overridable in reset(options=...).
        unknown = sorted(set(episode) - set(EPISODE_PARAM_KEYS))
        if unknown:
            raise TypeError(
                f"TargetTrackingEnv got unknown argument(s) {unknown}; valid: {constructor_keys()}"
            )
        self.defaults = EpisodeParams.from_mapping(episode)

        self.tau = dyn.TAU
        self.actions = dyn.action_table()
        self.A = dyn.transition_matrix(self.tau)
        self._chol_w1 = np.linalg.cholesky(dyn.noise_covariance(1.0, self.tau))
        self.sensor_fan = fan_angles(self.fov)
        self.full_fan = fan_angles(2 * np.pi)
        self._patch_lat, self._patch_fwd = self._patch_template()

        n = self.num_targets
        inf = np.inf
        per_low = [0.0, -np.pi, -inf, -inf, -inf, 0.0]
        per_high = [np.hypot(72.4, 72.4) + 1.0, np.pi, inf, inf, inf, 1.0]
        self.observation_space = spaces.Dict(
            {
                "maps": spaces.Box(-1.0, 1.0, (5, self.im_size, self.im_size), np.float32),
                "features": spaces.Box(
                    np.array(per_low * n + [0.0, -np.pi], dtype=np.float32),
                    np.array(per_high * n + [self.sensor_range, np.pi], dtype=np.float32),
                    dtype=np.float32,
                ),
            }
        )
        self.action_space = spaces.Discrete(len(self.actions))
        self._renderer = None
        self.grid: GridLookup | None = None

    # ------------------------------------------------------------------ map ----------------
    def _set_map(self, indices: Sequence[int], rotations: Sequence[float]) -> None:
        occ = compose_map(self.library, indices, rotations, MAP_CELLS)
        self.obstacle_indices = [int(i) for i in indices]
        self.obstacle_rotations = [float(r) for r in rotations]
        # The padding must hold the sensor fan and the local maps (outside reads blocked);
        # the farthest local-map cell is the far-ahead patch's corner, (2, 0.5) patch sides.
        local_reach = math.hypot(2.0, 0.5) * self.im_size * MAP_RES
        pad = math.ceil(max(self.sensor_range, local_reach) / MAP_RES) + 3
        self.grid = GridLookup(occ, MAP_RES, MAP_ORIGIN, pad=pad)
        self._col = layout_collision_grid(
            self.library, indices, rotations, self.margin, MAP_RES, self.collision_window
        )
        self._lo = self.grid.mapmin + self.margin
        self._hi = self.grid.mapmax - self.margin
        self._belief_lo[:2] = self.grid.mapmin
        self._belief_hi[:2] = self.grid.mapmax
        if self._geo is not None:  # ringed, 0 = blocked, as env.geodesic takes it
            self._passable = np.pad(~occ, 1).astype(np.uint8)

    def is_collision(self, p: np.ndarray) -> np.ndarray:
        """Collision test of points (..., 2): out of the map with the margin, or an obstacle
        within the margin window of the point's cell (coco66/ttenv `ttenv/maps/map_utils.py`,
        `GridMap.is_collision`)."""
        p = np.asarray(p, dtype=np.float64)
        out = np.any((p < self._lo) | (p > self._hi), axis=-1)
        c = np.minimum(np.maximum(self.grid.cell_of(p), 0), MAP_CELLS - 1)
        return out | self._col[c[..., 1], c[..., 0]]

    def collides(self, x: float, y: float) -> bool:
        """``is_collision`` for one point, in plain Python (the per-step hot path)."""
        if x < self._lo[0] or y < self._lo[1] or x > self._hi[0] or y > self._hi[1]:
            return True
        cx = min(int(math.floor((x - self.grid.mapmin[0]) / MAP_RES)), MAP_CELLS - 1)
        cy = min(int(math.floor((y - self.grid.mapmin[1]) / MAP_RES)), MAP_CELLS - 1)
        return bool(self._col[cy, cx])

    def blocked_actions(self) -> np.ndarray:
        """Per action, whether its move from the current pose would collide (``step`` would
        then leave the robot where it is and count a collision). Privileged: the policy's
        observation does not hold it; training may use it (``agent.collision_margin``)."""
        out = np.zeros(len(self.actions), dtype=bool)
        for k, (v, w) in enumerate(self.actions):
            p = dyn.se2_step(self.agent, v, w, self.tau)
            out[k] = self.collides(p[0], p[1])
        return out

    # ------------------------------------------------------------------ reset --------------
    def reset(self, *, seed: int | None = None, options: Mapping[str, Any] | None = None):
        self._begin_episode(seed, options)
        # lambda, indexed [cy, cx], kept as lambda = exp(L - stamp): L is the running sum of
        # log decays and stamp the value of L when the cell was last scanned (+inf: never).
        # The per-step decay is then one addition, and a just-scanned cell reads exactly 1.
        # Padded like the grid so that rays and local maps index it flat.
        shape = self.grid.blocked_padded.shape
        self._visit_stamp = np.full(shape, np.inf)
        self._visit_log = 0.0
        self._visit_count = np.zeros(shape, dtype=np.int64)

        observed = self._observe_and_update()
        obs, info = self._finish_step(0.0, 0.0, observed, collision=False)
        if self.render_mode == "human":
            self.render()
        return obs, info

    def check_reset_options(self, options: Mapping[str, Any] | None) -> None:
        """Refuse unknown reset options, naming them and the valid ones."""
        unknown = sorted(set(options or {}) - set(RESET_OPTION_KEYS))
        if unknown:
            raise ValueError(
                f"unknown reset option(s) {unknown}; valid options: {list(RESET_OPTION_KEYS)}"
            )

    def _begin_episode(self, seed: int | None, options: Mapping[str, Any] | None) -> None:
        """Seed, then draw (or take) the episode: map, poses, beliefs; everything of ``reset``
        before the first observation (the batched environment shares this part)."""
        super().reset(seed=seed)
        self.check_reset_options(options)
        options = dict(options or {})
        episode = options.pop("episode", None)
        self.params = self.defaults.updated(options) if options else self.defaults
        q, q_b = self.params.q, self.params.q_b_eff
        self.nu_max = self.params.nu_max
        self.q, self.q_b = q, q_b
        self.W_b = dyn.noise_covariance(q_b, self.tau)
        self._belief_lo = np.array([0.0, 0.0, -self.nu_max, -self.nu_max])
        self._belief_hi = np.array([72.4, 72.4, self.nu_max, self.nu_max])
        self._chol_w = np.sqrt(q) * self._chol_w1
        rng = self.np_random
        n = self.num_targets

        ep = self._check_episode(episode) if episode is not None else {}
        if "obstacles" in ep:
            self._set_map(ep["obstacles"], ep["rotations"])
        else:
            self._set_map(*sample_map_layout(self.library, rng))

        if "agent" in ep:
            agent, beliefs_xy, targets = ep["agent"], ep["beliefs"][:, :2], ep["targets"]
            belief_vel = ep["beliefs"][:, 2:]
        else:
            agent, beliefs_xy, targets_xy = self._sample_poses(self.params)
            targets = np.hstack([targets_xy, np.zeros((n, 2))])
            belief_vel = np.zeros((n, 2))
        self.agent = np.array(agent, dtype=np.float64)
        self.targets = np.array(targets, dtype=np.float64)
        self.belief_mean = np.hstack([beliefs_xy, belief_vel]).astype(np.float64)
        # Everything needed to replay this episode's start with options={"episode": ...}.
        self.episode_spec = {
            "obstacles": list(self.obstacle_indices),
            "rotations": list(self.obstacle_rotations),
            "agent": self.agent.tolist(),
            "beliefs": self.belief_mean.tolist(),
            "targets": self.targets.tolist(),
        }
        self.belief_cov = np.repeat(self.init_cov * np.eye(4)[None], n, axis=0)
        self.target_paths = ep.get("target_paths")
        self._path_index = np.zeros(n, dtype=np.int64)
        self.discovered = np.full(n, not self.params.frozen)
        self.num_collisions = 0
        self.t = 0
        self.agent_path = [self.agent[:2].copy()]
        self.target_path = [self.targets[:, :2].copy()]

    def _check_episode(self, ep: Mapping[str, Any]) -> dict:
        """Validate an explicit episode: obstacles/rotations, agent, beliefs, targets, paths."""
        unknown = sorted(set(ep) - set(EPISODE_KEYS))
        if unknown:
            raise ValueError(f"unknown episode key(s) {unknown}; valid keys: {list(EPISODE_KEYS)}")
        n = self.num_targets
        out: dict[str, Any] = {}
        if ("obstacles" in ep) != ("rotations" in ep):
            raise ValueError("episode: give 'obstacles' and 'rotations' together")
        if "obstacles" in ep:
            out["obstacles"] = [int(i) for i in ep["obstacles"]]
            out["rotations"] = [float(r) for r in ep["rotations"]]
        pose_keys = {"agent", "beliefs", "targets"}
        if pose_keys & set(ep) and not pose_keys <= set(ep):
            raise ValueError("episode: give 'agent', 'beliefs' and 'targets' together")
        if "agent" in ep:
            agent = np.asarray(ep["agent"], dtype=np.float64)
            if agent.shape != (3,):
                raise ValueError(f"episode['agent'] must be [x, y, theta], got {ep['agent']!r}")
            out["agent"] = agent
            for key in ("beliefs", "targets"):
                arr = np.asarray(ep[key], dtype=np.float64)
                if arr.ndim != 2 or arr.shape[0] != n or arr.shape[1] not in (2, 4):
                    raise ValueError(
                        f"episode[{key!r}] must have shape ({n}, 2) or ({n}, 4), got {arr.shape}"
                    )
                if arr.shape[1] == 2:
                    arr = np.hstack([arr, np.zeros((n, 2))])
                if not np.isfinite(arr).all():
                    raise ValueError(f"episode[{key!r}] has non-finite values")
                out[key] = arr
        if ep.get("target_paths") is not None:
            paths = np.asarray(ep["target_paths"], dtype=np.float64)
            if paths.ndim != 3 or paths.shape[0] != n or paths.shape[2] != 4:
                raise ValueError(
                    f"episode['target_paths'] must have shape ({n}, T, 4), got {paths.shape}"
                )
            out["target_paths"] = paths
        return out

    def _draw_relative(self, origin, yaw, dist, ang, blocked, agent_xy):
        """First valid of MAX_DRAWS candidates at (dist, angle) from origin in frame ``yaw``."""
        rng = self.np_random
        lo, hi = ang
        if hi < lo:
            hi += 2 * np.pi
        phi = rng.uniform(lo, hi, MAX_DRAWS)
        rho = rng.uniform(dist[0], dist[1], MAX_DRAWS)
        glob = yaw + phi
        pts = origin[None, :] + rho[:, None] * np.stack([np.cos(glob), np.sin(glob)], 1)
        ok = ~self.is_collision(pts)
        if blocked is not None and ok.any():
            cand = np.flatnonzero(ok)
            ok[cand] = self.grid.line_of_sight_blocked(agent_xy, pts[cand]) == blocked
        if not ok.any():
            return None
        i = int(np.argmax(ok))
        return pts[i], float(dyn.wrap_angle(glob[i]))

    def _sample_poses(self, p: dict):
        """Agent uniform in the free map, beliefs at a2b from it, targets at b2t beyond them."""
        rng = self.np_random
        for _ in range(MAX_RESTARTS):
            cand = rng.uniform(self.grid.mapmin, self.grid.mapmax, (MAX_DRAWS, 2))
            free = np.flatnonzero(~self.is_collision(cand))
            if free.size == 0:
                continue
            agent_xy = cand[free[0]]
            agent = np.array([agent_xy[0], agent_xy[1], rng.uniform(-np.pi, np.pi)])
            beliefs, targets = [], []
            for _i in range(self.num_targets):
                b = self._draw_relative(
                    agent_xy, agent[2], p.a2b_dist, p.a2b_angle, p.blocked, agent_xy
                )
                if b is None:
                    break
                t = self._draw_relative(b[0], b[1], p.b2t_dist, p.b2t_angle, p.blocked, agent_xy)
                if t is None:
                    break
                beliefs.append(b[0])
                targets.append(t[0])
            if len(targets) == self.num_targets:
                return agent, np.array(beliefs), np.array(targets)
        raise RuntimeError(
            f"could not sample initial poses on map {self.map_name!r} after {MAX_RESTARTS} "
            f"agent draws with a2b_dist={p.a2b_dist}, a2b_angle={p.a2b_angle}, "
            f"b2t_dist={p.b2t_dist}, b2t_angle={p.b2t_angle}, blocked={p.blocked}: "
            "the ranges are impossible (or nearly so) for this map"
        )

    # ------------------------------------------------------------------ step ---------------
    def step(self, action):
        # Plain and numpy ints take the fast path; anything else goes through the space.
        ok = (
            0 <= action < self.action_space.n
            if isinstance(action, int | np.integer) and not isinstance(action, bool)
            else self.action_space.contains(action)
        )
        if not ok:
            raise ValueError(f"action={action!r} is not in {self.action_space}")
        v, w = self.actions[int(action)]
        proposed = dyn.se2_step(self.agent, v, w, self.tau)
        collision = self.collides(proposed[0], proposed[1])
        if collision:
            proposed[:2] = self.agent[:2]
            self.num_collisions += 1
        elif any(
            math.sqrt((tx - px) * (tx - px) + (ty - py) * (ty - py)) < self.target_margin
            for px, py in [proposed[:2].tolist()]
            for tx, ty in self.targets[:, :2].tolist()
        ):
            proposed[:2] = self.agent[:2]  # the robot may not drive into a target
        proposed[:2] = np.minimum(np.maximum(proposed[:2], self.grid.mapmin), self.grid.mapmax)
        self.agent = proposed

        for i in range(self.num_targets):
            if self.discovered[i]:
                self._move_target(i)
        self.t += 1
        observed = self._observe_and_update()
        self.agent_path.append(self.agent[:2].copy())
        self.target_path.append(self.targets[:, :2].copy())
        obs, info = self._finish_step(v, w, observed, collision)
        truncated = self.t >= self.episode_length
        if self.render_mode == "human":
            self.render()
        return obs, self._reward, False, truncated, info

    def _move_target(self, i: int) -> None:
        y = self.targets[i]
        if self.target_paths is not None:
            path = self.target_paths[i]
            k = min(self._path_index[i], len(path) - 1)
            self.targets[i] = path[k]
            self._path_index[i] += 1
            return
        rng = self.np_random
        pos, vel = y[:2].copy(), y[2:].copy()
        proposal = self.A @ y + noise_product(self._chol_w, rng.standard_normal(4))
        moving = vel[0] != 0.0 or vel[1] != 0.0
        collided = self.collides(proposal[0], proposal[1])
        closest = None
        if collided or (self.target_repulsion and moving):
            h = math.atan2(vel[1], vel[0])
            hit = self.grid.closest_obstacle_far(pos, self.full_fan + h, 1000.0)
            closest = None if hit is None else (hit[0], float(self.full_fan[hit[1]]))
        if collided:
            new_pos = pos
            new_vel = dyn.collision_velocity(vel, closest, rng.standard_normal(), rng.random())
        else:
            new_pos, new_vel = proposal[:2], proposal[2:]
        if self.target_repulsion and moving:
            new_vel = new_vel + dyn.repulsion_velocity(
                vel, closest, nu_bar=self.zeta_nu_bar, r_min=self.margin, tau=self.tau
            )
        new_pos = np.minimum(np.maximum(new_pos, self.grid.mapmin), self.grid.mapmax)
        self.targets[i, :2] = new_pos
        self.targets[i, 2:] = dyn.cap_speed(new_vel, self.nu_max)

    def _observe_and_update(self) -> np.ndarray:
        """Sense every target from the current pose and update the beliefs (posterior)."""
        r, alpha = range_bearing(self.targets[:, :2], self.agent)
        observed = (r <= self.sensor_range) & (np.abs(alpha) <= self.fov / 2)
        cand = np.flatnonzero(observed)
        if cand.size:
            occluded = self.grid.line_of_sight_blocked(self.agent[:2], self.targets[cand, :2])
            observed[cand[occluded]] = False
        rng = self.np_random
        sd = np.sqrt(np.diag(self.R))
        for i in np.flatnonzero(observed):
            z = np.array([r[i], alpha[i]]) + sd * rng.standard_normal(2)
            m, c = kf_update(self.belief_mean[i], self.belief_cov[i], z, self.agent, self.R)
            self.belief_mean[i] = self._clip_belief(m)
            self.belief_cov[i] = c
            self.discovered[i] = True
        self.logdet_post = logdet(self.belief_cov)
        return observed

    def _clip_belief(self, m: np.ndarray) -> np.ndarray:
        """Clip belief means (..., 4) to the map box and to +-nu_max per velocity component."""
        return np.minimum(np.maximum(m, self._belief_lo), self._belief_hi)

    def _finish_step(self, v: float, w: float, observed: np.ndarray, collision: bool):
        """Reward from the posterior, predict the beliefs, visit map, and the observation."""
        ld = self.logdet_post
        ld_mean = float(ld.mean()) if len(ld) > 1 else float(ld[0])
        ld_std = float(ld.std()) if len(ld) > 1 else 0.0
        reward = self.reward_c_mean * -ld_mean + self.reward_c_std * -ld_std
        if collision:
            reward = min(0.0, reward) - self.collision_penalty
        self._reward = float(reward)

        for i in range(self.num_targets):  # in place, symmetrised
            kf_predict_into(self.belief_mean[i], self.belief_cov[i], self.A, self.W_b)
        self.belief_mean = self._clip_belief(self.belief_mean)
        self.logdet_pred = logdet(self.belief_cov)

        fan = self.grid.fan(self.agent[:2], self.sensor_fan + self.agent[2], self.sensor_range)
        scanned = fan.scanned()
        new_cells = 0
        if not observed.any():
            counts = self._visit_count.ravel()
            new_cells = len(np.unique(scanned[counts[scanned] == 0]))  # rays share cells
            counts[scanned] += 1  # once per scanned cell
        v_bar = sum(math.sqrt(b[2] * b[2] + b[3] * b[3]) for b in self.belief_mean.tolist())
        v_bar /= self.num_targets
        self._visit_log += self.tau * v_bar / self.sensor_range * math.log(self.visit_decay_base)
        self._visit_stamp.ravel()[scanned] = self._visit_log

        hit = fan.closest_hit(self.sensor_range)
        o = (self.sensor_range, np.pi) if hit is None else (hit[0], self.sensor_fan[hit[1]])
        features = np.empty(6 * self.num_targets + 2, dtype=np.float32)
        features[:-2] = self._target_features(v, w, observed).ravel()
        features[-2:] = o
        obs = {"maps": self._local_maps(), "features": features}
        info = {
            "observed": observed.copy(),
            "discovered": self.discovered.copy(),
            "logdet_pred": self.logdet_pred.copy(),
            "logdet_post": ld.copy(),
            "collision": collision,
            "num_collisions": self.num_collisions,
            "agent_pose": self.agent.copy(),
            "target_states": self.targets.copy(),
            "belief_mean": self.belief_mean.copy(),
            "belief_cov": self.belief_cov.copy(),
            "mean_nlogdetcov": -ld_mean,
            "std_nlogdetcov": -ld_std,
            "new_cells": new_cells,
        }
        if self._geo is not None:
            g = self._geo
            info["geodesic_to_belief"] = distance_to_beliefs(
                self._passable, self.agent, self.belief_mean, self.grid.mapmin, MAP_RES,
                g.seen, g.take(self.num_targets), g.queue,
            )  # fmt: skip
        return obs, info

    def _target_features(self, v: float, w: float, observed: np.ndarray) -> np.ndarray:
        """[r, alpha, r_dot, alpha_dot, log det Sigma_pred, observed] per target (paper, Eq. (5);
        as `TargetTrackingEnv1.state_func` in coco66/ttenv `ttenv/target_tracking.py`).

        The predicted belief in the robot frame, q = R(theta)^T (p - x), and its rate
        q_dot = R_dot^T (p - x) + R^T (p_dot - u), with u the robot velocity of the
        reference (its signed-omega quirk included). Computed in
        ``attn_cli.env.numerics.target_features_into``, which the batched env runs too.
        """
        out = np.empty(6 * self.num_targets)
        target_features_into(
            self.agent, float(v), float(w), self.belief_mean, self.logdet_pred, observed, out
        )
        return out.reshape(self.num_targets, 6)

    # ------------------------------------------------------------------ local maps ---------
    def _patch_template(self) -> tuple[np.ndarray, np.ndarray]:
        """Local (lateral, forward) sample points [ch, i_fwd, j_lat] of the five patches."""
        im, res = self.im_size, MAP_RES
        w = im * res
        k = (np.arange(im) + 0.5) * res
        lat = np.stack([np.broadcast_to(x0 * w + k[None, :], (im, im)) for x0, _ in PATCH_CORNERS])
        fwd = np.stack([np.broadcast_to(y0 * w + k[:, None], (im, im)) for _, y0 in PATCH_CORNERS])
        return np.ascontiguousarray(lat), np.ascontiguousarray(fwd)

    @property
    def visit_freq(self) -> np.ndarray:
        """The visit-frequency map lambda, indexed [cy, cx] (a copy)."""
        p = self.grid.PAD
        return exp_array(self._visit_log - self._visit_stamp[p:-p, p:-p])

    @property
    def visit_count(self) -> np.ndarray:
        """Per cell, the number of steps without any observed target that scanned it."""
        p = self.grid.PAD
        return self._visit_count[p:-p, p:-p].copy()

    def _local_maps(self) -> np.ndarray:
        """Five egocentric patches: occupancy ahead (+1 obstacle, -1 free) and the visit
        frequency left, right, far ahead and behind (obstacle +1, free lambda - 1)."""
        x, y, th = self.agent
        c, s = math.cos(th), math.sin(th)
        lat, fwd = self._patch_lat, self._patch_fwd
        # Local (lateral -> right, forward) to global: R(theta - pi/2).
        gx = lat * s + fwd * c + x
        gy = fwd * s - lat * c + y
        g = self.grid
        idx = g.flat_index(
            np.floor((gx - g.mapmin[0]) / MAP_RES), np.floor((gy - g.mapmin[1]) / MAP_RES)
        )
        blocked = g._flat[idx]
        out = np.empty(idx.shape, dtype=np.float32)
        out[0] = np.where(blocked[0], 1.0, -1.0)
        # Visit channels: lambda - 1 inside the 1 m bounds margin, -1 outside, +1 obstacle.
        vx, vy = gx[1:], gy[1:]
        inside = (
            (vx >= self._lo[0]) & (vx <= self._hi[0]) & (vy >= self._lo[1]) & (vy <= self._hi[1])
        )
        lam = exp_array(self._visit_log - self._visit_stamp.ravel()[idx[1:]])
        out[1:] = np.where(blocked[1:], 1.0, np.where(inside, lam - 1.0, -1.0))
        return out

    # ------------------------------------------------------------------ rendering ----------
    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode=...")
            return None
        from attn_cli.env.render import Renderer

        if self._renderer is None:
            self._renderer = Renderer(self)
        return self._renderer.draw(human=self.render_mode == "human")

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


__all__ = ["TargetTrackingEnv", "BUILTIN_MAPS"]
