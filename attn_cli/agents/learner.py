"""What every learner's run does besides learning (the value learners' ``Trainer`` and ``PPO``):
validation and model selection, the model files, and the run's summary.

A subclass sets ``agent``, ``run``, ``out_dir``, ``evaluator``, ``config``, ``step``,
``episode``, ``best_score``, ``best_online`` and ``recent_returns``, and names its network
(``network``) and when learning has started (``learning_started``).
"""

from __future__ import annotations

import copy
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from attn_cli.agents import checkpoint as C
from attn_cli.agents.logs import TrainingLogs
from attn_cli.io import atomic_write_json
from attn_cli.policies.learned import LearnedPolicy


def linear_schedule(start: float, end: float, duration: float, t: int) -> float:
    """From ``start`` at t = 0 linearly to ``end`` at t = ``duration``, then ``end``."""
    frac = min(1.0, t / max(duration, 1.0))
    return start + frac * (end - start)


def crossed(before: int, after: int, every: int) -> bool:
    """Whether a multiple of ``every`` lies in (before, after]: a step of several env steps
    passed a validation or checkpoint point."""
    return after // every > before // every


class Learner:
    """Validation, selection and model files of a training run (see the module)."""

    @property
    def network(self):
        """The network an evaluated model of this run acts with."""
        raise NotImplementedError

    def learning_started(self) -> bool:
        raise NotImplementedError

    def _select_online(self) -> None:
        """The reference's model selection (deepadfq.py): keep the weights whose mean online
        return over the last 100 training episodes is the best so far, once learning has
        started and 10 episodes are done."""
        if not self.learning_started() or len(self.recent_returns) < 10:
            return
        m = float(np.mean(self.recent_returns))
        if m > self.best_online:
            self.best_online = m
            self.save_model(self.out_dir / "best_online.pt", m)

    def _evaluate(self, logs: TrainingLogs) -> None:
        """Validate as ``attn eval`` runs a model (on the CPU, epsilon ``agent.test_eps``);
        keep a snapshot and the best model."""
        net = self.network
        was_training = net.training
        net.eval()
        if next(net.parameters()).device.type != "cpu":
            net = copy.deepcopy(net).cpu()
        policy = LearnedPolicy.from_network(net, self.agent.test_eps, name=self.agent.name)
        rows, score = self.evaluator(policy)
        self.network.train(was_training)
        for r in rows:
            logs.evaluation({"step": self.step, **r, "score": score})
        if self.run.snapshots:
            self.save_model(self.out_dir / "snapshots" / f"step_{self.step:06d}.pt", score)
        if score > self.best_score:
            self.best_score = score
            self.save_model(self.out_dir / "best.pt", score)

    def _validate_at_start(self, logs: TrainingLogs) -> None:
        """A new run's validation at step 0 (when it has validation episodes)."""
        if self.evaluator is not None and self.run.eval_episodes > 0:
            if self.run.progress:
                print(f"validation at step 0 ({self.run.eval_episodes} episodes per task) ...")
            self._evaluate(logs)

    def _after_steps(
        self, logs: TrainingLogs, before: int, t_session: float, checkpoint_due: bool
    ) -> tuple[bool, str | None]:
        """After the env steps (before, step] of a learner on N envs (``needs_reset``,
        ``_interrupts``, ``save_state``): validate at each ``eval_every`` crossed; write the
        training state at the end, and at the first point past a ``checkpoint_every`` (or a
        stop) at which every env is between episodes, so that a resume is exact. Returns
        whether a checkpoint is still due, and "interrupted" or "stopped" when the loop ends
        here (else None)."""
        run = self.run
        if (
            self.evaluator is not None
            and run.eval_episodes > 0
            and crossed(before, self.step, run.eval_every)
        ):
            self._evaluate(logs)
        checkpoint_due = checkpoint_due or crossed(before, self.step, run.checkpoint_every)
        last = self.step >= run.total_steps
        stop = run.stop_at is not None and self.step >= run.stop_at and not last
        between = bool(self.needs_reset.all())  # every env between episodes
        if last or (between and (self._interrupts or stop or checkpoint_due)):
            self.save_state(time.perf_counter() - t_session, mid_episode=not between)
            checkpoint_due = False
            if not last and (self._interrupts or stop):
                return checkpoint_due, "interrupted" if self._interrupts else "stopped"
        return checkpoint_due, None

    # -- files ---------------------------------------------------------------------------

    def _model_entries(self, score: float | None) -> dict[str, Any]:
        return C.model_entries(self.agent.algo, self.network, self.config, self.step, score)

    def save_model(self, path: Path, score: float | None = None) -> Path:
        return C.save(path, self._model_entries(score))

    def _progress_bar(self):
        """The tqdm bar of a session (``run.progress``), or None."""
        if not self.run.progress:
            return None
        from tqdm import tqdm

        return tqdm(
            total=self.run.total_steps,
            initial=self.step,
            unit="step",
            dynamic_ncols=True,
            desc=f"{self.agent.name} seed {self.run.seed}",
        )

    def _end_session(self, status: str, t_session: float, **extra: Any) -> dict[str, Any]:
        """After a session's loop: an interrupted or stopped run says how to continue it (its
        state is saved); a finished one writes its final models and summary."""
        wall = self.wall_before + time.perf_counter() - t_session
        if status != "finished":
            print(
                f"\n{status} at step {self.step}: state saved to "
                f"{self.out_dir / 'checkpoint.pt'}; continue with "
                f"`attn train resume={self.out_dir}`"
            )
            return {"status": status, "step": self.step, "wall_s": wall}
        return self._finish(wall, **extra)

    def _finish(self, wall: float, **extra: Any) -> dict[str, Any]:
        """The final models (``last.pt``, ``model.pt`` by ``run.select``) and ``summary.json``."""
        self.save_model(self.out_dir / "last.pt", None)
        best = self.out_dir / {"best": "best.pt", "online": "best_online.pt"}.get(
            self.run.select, "last.pt"
        )
        if self.run.select != "last" and best.is_file():
            chosen = C.load(best)
            chosen.pop("path", None)
            C.save(self.out_dir / "model.pt", chosen)
            model_step = int(chosen["step"])
        else:
            self.save_model(self.out_dir / "model.pt", None)
            model_step = self.step
        summary = {
            "status": "finished",
            "agent": self.agent.name,
            "algo": self.agent.algo,
            "seed": self.run.seed,
            "steps": self.step,
            "episodes": self.episode,
            **extra,
            "wall_s": wall,
            "best_score": self.best_score if math.isfinite(self.best_score) else None,
            "best_online_return": self.best_online if math.isfinite(self.best_online) else None,
            "model": str(self.out_dir / "model.pt"),
            "model_step": model_step,
            "select": self.run.select,
            "mean_return_last_100": float(np.mean(self.recent_returns))
            if self.recent_returns
            else None,
        }
        atomic_write_json(self.out_dir / "summary.json", summary)
        return summary
