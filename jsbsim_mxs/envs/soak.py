"""Soak test of `jsbsim_mxs/MXS-v0`: many random steps over every configuration, hunting crashes.

Cycles through environment configurations (all four manoeuvres, waypoints, the reduced
observation, several manoeuvres with a one-hot, start noise, the JSBSim trim start, ANSI
rendering), flies random actions from a seeded generator (uniform, held, bang-bang and near-trim
styles, with occasional wild but finite values up to ±1e3 that the env must clip), resets at random
mid-episode and, often, from random linking states (u −5..40 m/s, w −20..20 m/s, θ −π..π,
q −5..5 rad/s, random elevator and throttle; now and then u 61..90 m/s, beyond the model's
validity, which the env must end as diverged).

Counts exceptions raised by reset/step/render (the first few tracebacks go to stderr),
non-finite observations or rewards, observations outside the observation space, linking starts
that do not start where asked (pitch, u, w; reported, not fatal), divergences
(`info["diverged"]`) and episodes, and prints one JSON summary line on stdout. Exits 1 if there was
any exception, non-finite observation or non-finite reward.

    python -m jsbsim_mxs.envs.soak --steps 1000000 --seed 0
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
import traceback
import warnings

import gymnasium as gym
import numpy as np

# The module:id form makes gym import the package, which registers the id, as a user would.
ENV_ID = "jsbsim_mxs:jsbsim_mxs/MXS-v0"
MAX_RATE = math.radians(60.0)
WAYPOINTS = {"x_lim": 45.0, "w_wp": 0.15, "waypoints": [(10.0, -2.0), (30.0, 5.0)]}
CONFIGS: list[dict] = [
    {"manoeuvre": "descent"},
    {"manoeuvre": "descent", **WAYPOINTS},
    {"manoeuvre": "hover"},
    {"manoeuvre": "turnaround", "reduced_observation": True},
    {"manoeuvre": "climb", "reduced_observation": True},
    {"manoeuvres": ["hover", "descent"], "reduced_observation": True},
    {"manoeuvres": ["hover", "descent"], "reduced_observation": True, "w_theta": 1.0,
     "airspeed_noise": 1.0, "gamma_noise": 0.2},
    {"manoeuvres": ["descent", "hover", "turnaround", "climb"], "airspeed_noise": 1.0},
    {"manoeuvre": "descent", "start": "trim", "w_theta": 0.5},
    {"manoeuvre": "climb", "start": "trim", "airspeed": 20.0},
    {"manoeuvre": "hover", "airspeed_noise": 1.0, "gamma_noise": 0.2, "render_mode": "ansi"},
    {"manoeuvre": "turnaround", "max_steps": 300, "w_climb": 2.0},
    {"manoeuvres": ["hover", "descent"], "reduced_observation": True, "airspeed_noise": 1.0,
     "alpha_noise": 0.2, "air_data": True,
     "wind_randomisation": {"steady": {"north": [-3, 3], "down": [-1, 1]},
                            "gust": {"probability": 0.5, "north": [-2, 2], "down": [-2, 2],
                                     "start": [0, 5], "rise": [0.1, 1], "hold": [0, 1],
                                     "fall": [0.1, 1]},
                            "turbulence": {"model": "tustin",
                                           "severity": ["none", "light", "severe"]}}},
    {"manoeuvre": "climb", "reduced_observation": True, "actuator": True,
     "wind": {"steady": {"north": -5.0}, "turbulence": {"severity": "moderate"}}},
]
STYLES = ("uniform", "held", "bang", "trim")
MAX_TRACEBACKS = 5


class Soak:
    def __init__(self, seed: int, reset_every: int) -> None:
        self.resets = 0
        self.started: set[int] = set()  # envs reset successfully at least once
        self.rng = np.random.default_rng(seed)
        self.reset_every = reset_every
        self.envs = [gym.make(ENV_ID, **cfg) for cfg in CONFIGS]
        self.counts = {"steps": 0, "episodes": 0, "exceptions": 0, "nonfinite_obs": 0,
                       "refused_starts": 0, "accepted_bad_starts": 0,
                       "nonfinite_reward": 0, "obs_out_of_space": 0, "diverged": 0,
                       "linking_starts": 0, "start_mismatch": 0, "seeded_resets": 0,
                       "wild_actions": 0}
        self.by_kind: dict[str, int] = {}
        self.ends: dict[str, int] = {}
        self.max_abs_reward = 0.0

    # --- bookkeeping ----------------------------------------------------------------------
    def exception(self, where: str, cfg: dict, extra: object) -> None:
        self.counts["exceptions"] += 1
        kind = f"{where}: {sys.exc_info()[0].__name__}"
        self.by_kind[kind] = self.by_kind.get(kind, 0) + 1
        if self.counts["exceptions"] <= MAX_TRACEBACKS:
            print(f"--- exception in {where} (config {cfg}, {extra!r}) at step "
                  f"{self.counts['steps']}", file=sys.stderr)
            traceback.print_exc(file=sys.stderr)

    def check_obs(self, env: gym.Env, obs: np.ndarray) -> None:
        if not np.isfinite(obs).all():
            self.counts["nonfinite_obs"] += 1
        elif obs.shape != env.observation_space.shape or not env.observation_space.contains(obs):
            self.counts["obs_out_of_space"] += 1

    # --- random choices -------------------------------------------------------------------
    def random_state(self) -> dict[str, float]:
        r = self.rng
        theta = r.uniform(-math.pi, math.pi)
        if r.random() < 0.1:  # the awkward ones: vertical (Euler gimbal lock) and inverted
            theta = r.choice([math.pi / 2, -math.pi / 2, math.pi, -math.pi, 0.0])
        state = {"u": r.uniform(-5.0, 40.0), "w": r.uniform(-20.0, 20.0),
                 "theta": theta, "q": r.uniform(-5.0, 5.0)}
        if r.random() < 0.5:
            state["elevator"] = r.uniform(-0.52, 0.52)
            state["throttle"] = r.uniform(0.0, 1.0)
        if r.random() < 0.03:  # outside the envelope: the env must refuse it with ValueError
            state[str(r.choice(["u", "elevator", "throttle"]))] = float(r.choice([61.0, 0.6, 1.2]))
        return {k: float(v) for k, v in state.items()}

    @staticmethod
    def outside_envelope(state: dict[str, float]) -> bool:
        return (math.hypot(state["u"], state["w"]) > 60.0 or abs(state.get("elevator", 0)) > 0.5236
                or not 0.0 <= state.get("throttle", 0.5) <= 1.0)

    def action(self, style: str, held: np.ndarray, trim_throttle: float) -> np.ndarray:
        r = self.rng
        if r.random() < 0.01:  # wild but finite: the env must clip it
            self.counts["wild_actions"] += 1
            if r.random() < 0.5:
                return r.choice([-1e3, 1e3], size=2).astype(np.float32)
            return r.uniform(-1e3, 1e3, size=2).astype(np.float32)
        if style == "uniform":
            return np.array([r.uniform(-MAX_RATE, MAX_RATE), r.uniform(0.0, 1.0)], np.float32)
        if style == "held":
            if r.random() < 0.05:
                held[:] = (r.uniform(-MAX_RATE, MAX_RATE), r.uniform(0.0, 1.0))
            return held.astype(np.float32)
        if style == "bang":
            return np.array([r.choice([-MAX_RATE, 0.0, MAX_RATE]), r.choice([0.0, 1.0])],
                            np.float32)
        return np.array([r.normal(0.0, 0.05), np.clip(trim_throttle + r.normal(0.0, 0.05), 0, 1)],
                        np.float32)

    # --- the loop -------------------------------------------------------------------------
    def reset(self, index: int) -> dict | None:
        env, cfg, r = self.envs[index], CONFIGS[index], self.rng
        seed = None
        options: dict = {}
        if r.random() < 0.1:
            seed = int(r.integers(0, 2**31 - 1))
            self.counts["seeded_resets"] += 1
        if r.random() < 0.3:
            options["state"] = self.random_state()
            self.counts["linking_starts"] += 1
        self.resets += 1
        if self.resets % 10 == 5:
            # Every tenth reset is a start outside the envelope, so that every soak checks the
            # refusal (the random ones above are rare: a short soak could meet none). Not an
            # env's first reset: gymnasium's passive checker fails every later step of an env
            # whose first reset raised.
            options["state"] = {**self.random_state(), "u": 61.0, "w": 0.0}
        if "manoeuvres" in cfg and r.random() < 0.3:
            options["manoeuvre"] = str(r.choice(cfg["manoeuvres"]))
        if index not in self.started:
            options.pop("state", None)  # see above: an env's first reset must succeed
        refuse = "state" in options and self.outside_envelope(options["state"])
        try:
            obs, info = env.reset(seed=seed, options=options or None)
        except ValueError:
            if not refuse:
                self.exception("reset", cfg, {"seed": seed, "options": options})
            else:
                self.counts["refused_starts"] += 1
            return None
        except Exception:
            self.exception("reset", cfg, {"seed": seed, "options": options})
            return None
        self.started.add(index)
        if refuse:
            self.counts["accepted_bad_starts"] += 1
        self.counts["episodes"] += 1
        self.check_obs(env, obs)
        st = options.get("state")
        if st is not None:
            # The start must be the one asked for (pitch modulo 2π, body velocities; in wind
            # the asked velocities are air-relative and the observed ones not, so pitch only).
            dpitch = math.remainder(float(info["pitch"]) - st["theta"], 2 * math.pi)
            iu, iw = (2, 3) if cfg.get("reduced_observation") else (3, 5)
            calm = not info.get("wind_spec")
            if (abs(dpitch) > 1e-6 or (calm and abs(float(obs[iu]) - st["u"]) > 1e-4)
                    or (calm and abs(float(obs[iw]) - st["w"]) > 1e-4)):
                self.counts["start_mismatch"] += 1
                if self.counts["start_mismatch"] <= MAX_TRACEBACKS:
                    print(f"--- start mismatch (config {cfg}): asked {st}, got pitch "
                          f"{info['pitch']!r}, u {obs[iu]!r}, w {obs[iw]!r}", file=sys.stderr)
        return info

    def run(self, total: int, progress_every: int = 100_000) -> dict:
        r = self.rng
        index = -1
        need_reset = True
        env = self.envs[0]
        style, held, trim_throttle = "uniform", np.zeros(2), 0.25
        start = time.perf_counter()
        while self.counts["steps"] < total:
            if need_reset:
                index = (index + 1) % len(self.envs)
                env = self.envs[index]
                info = self.reset(index)
                if info is None:
                    self.counts["steps"] += 1  # a failing reset still moves the soak on
                    continue
                need_reset = False
                style = STYLES[int(r.integers(len(STYLES)))]
                held = np.array([r.uniform(-MAX_RATE, MAX_RATE), r.uniform(0.0, 1.0)])
                trim_throttle = float(info.get("throttle", 0.25))  # the start's throttle
            a = self.action(style, held, trim_throttle)
            cfg = CONFIGS[index]
            try:
                obs, reward, terminated, truncated, info = env.step(a)
            except Exception:
                self.exception("step", cfg, a)
                need_reset = True
                self.counts["steps"] += 1
                continue
            self.counts["steps"] += 1
            self.check_obs(env, obs)
            if not math.isfinite(reward):
                self.counts["nonfinite_reward"] += 1
            else:
                self.max_abs_reward = max(self.max_abs_reward, abs(reward))
            if info.get("diverged"):
                self.counts["diverged"] += 1
            if terminated or truncated:
                reason = str(info.get("end_reason"))
                self.ends[reason] = self.ends.get(reason, 0) + 1
                need_reset = True
            elif r.random() < 1.0 / self.reset_every:
                need_reset = True
            if cfg.get("render_mode") == "ansi" and r.random() < 0.01:
                try:
                    text = env.render()
                    if not isinstance(text, str) or "x=" not in text:
                        raise TypeError(f"ansi render gave {text!r}")
                except Exception:
                    self.exception("render", cfg, None)
            n = self.counts["steps"]
            if n % progress_every == 0:
                rate = n / (time.perf_counter() - start)
                print(f"[soak] {n} steps, {self.counts['episodes']} episodes, "
                      f"{self.counts['exceptions']} exceptions, {self.counts['nonfinite_obs']} "
                      f"non-finite obs, {self.counts['diverged']} diverged, {rate:.0f} steps/s",
                      file=sys.stderr, flush=True)
        elapsed = time.perf_counter() - start
        for env in self.envs:
            env.close()
        out = dict(self.counts)
        out["steps_per_s"] = round(self.counts["steps"] / elapsed, 1)
        out["seconds"] = round(elapsed, 2)
        out["max_abs_reward"] = self.max_abs_reward
        out["exception_kinds"] = self.by_kind
        out["end_reasons"] = dict(sorted(self.ends.items()))
        return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=1_000_000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--reset-every", type=int, default=400,
                   help="mean number of steps between random mid-episode resets")
    args = p.parse_args(argv)
    # Gymnasium's passive checker may warn once per env; keep stderr for real problems.
    warnings.filterwarnings("ignore", message=".*we recommend using a symmetric and normalized")
    summary = Soak(args.seed, args.reset_every).run(args.steps)
    print(json.dumps(summary), flush=True)
    bad = (summary["exceptions"] + summary["nonfinite_obs"] + summary["nonfinite_reward"]
           + summary["accepted_bad_starts"])
    return 1 if bad > 0 else 0


if __name__ == "__main__":
    sys.exit(main())
