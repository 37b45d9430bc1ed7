"""Pretrain a new PPO run's policy by imitating a demonstrator (`train.imitate`), then train it.

DAgger (Ross, Gordon and Bagnell, 2011, "A reduction of imitation learning and structured
prediction to no-regret online learning"): the demonstrator flies `imitate_episodes` episodes of
the run's own environment and the actor's mean action is fitted to its actions (mean squared
error, each action divided by its half-range); then, `imitate_rounds` times, the policy flies as
many episodes itself, every state it visits is labelled with the action the demonstrator would
take there, and the actor is fitted again to everything so far. Last, the policy flies once more,
with its exploration noise as PPO will fly it, and the critic is fitted to the discounted returns
(`gamma` of the run) of those flights, so that PPO's first advantages come from the value of the
policy it trains, not from a random network.
Only the weights change: the exploration noise (`log_std`), PPO's optimiser and every training
env are untouched, and everything here is drawn from the run's seed, so a run is reproducible.

`imitate_keep` (λ > 0) keeps the imitation in PPO's loss: every PPO gradient step also descends
λ × the actor's imitation loss on a random minibatch (PPO's `batch_size`) of the DAgger data, as in
Rajeswaran et al. (2018, "Learning complex dexterous manipulation with deep reinforcement learning
and demonstrations", DAPG). Its gradient is added after PPO's own clip (`keep`). The data is kept
in the run folder (`DATASET`) so that a resumed run goes on with it; the mean loss is logged as
`train/imitation_loss`.

Why: from a developed spin a freshly initialised policy almost never holds level flight, and
PPO's seeds then differ in whether they stumble on a recovery early (docs/RESULTS.md, "Spin
recovery"). Starting from the standard recovery every seed begins where the baseline is.

The demonstrators are `jsbsim_mxs.flight.demonstrators`'. The spin's standard recovery drives the
elevator from its present deflection, which a policy sees only with `env.observe_elevator`:
without it the labels contradict each other and DAgger's later rounds fit worse (RESULTS).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..flight.demonstrators import DEMONSTRATORS
from .config import RunConfig
from .runs import RunError

# The episode seeds of the demonstrations: far from the runs' own (seed + rank) and the test
# starts of tools/spin_recovery_baseline.py (seed 1), so imitation never sees a test start.
SEED_BASE = 1_000_000
EPOCHS = 30  # passes over the data per fit of the actor (about 20,000 more states a round)
CRITIC_EPOCHS = 100  # the returns reach 200 from a network that starts near 0: more passes
MINIBATCH = 256
LEARNING_RATE = 1e-3
DATASET = "imitation.npz"  # the labelled states a run with imitate_keep > 0 keeps


def check(cfg: RunConfig) -> None:
    """A RunError naming the key if `cfg`'s `train.imitate` cannot be applied to its run."""
    name = cfg.train.get("imitate", "")
    if _falls(cfg) and _weight(cfg) <= 0:
        raise RunError("train.imitate_keep_schedule = 'linear' lowers train.imitate_keep over "
                       "the run; it needs train.imitate_keep > 0")
    if not name:
        if _weight(cfg) > 0:
            raise RunError("train.imitate_keep keeps the imitation's loss in PPO's; it needs "
                           "train.imitate (a demonstrator)")
        return
    manoeuvre, six_dof, _ = DEMONSTRATORS[name]
    where = f"train.imitate = {name!r}"
    if cfg.train.get("init_from"):
        raise RunError(f"{where} and train.init_from both set the first weights; choose one")
    if cfg.algo != "PPO":
        raise RunError(f"{where}: imitation pretrains PPO's actor and critic; train.algo is "
                       f"{cfg.algo}")
    if cfg.env.get("manoeuvre") != manoeuvre or bool(cfg.env["six_dof"]) != six_dof:
        raise RunError(f"{where} demonstrates {manoeuvre} on "
                       f"{'MXS6-v0' if six_dof else 'MXS-v0'}; this run flies "
                       f"{cfg.env.get('manoeuvre') or cfg.env.get('manoeuvres')} on "
                       f"{cfg.env_id().split('/')[-1]}")
    if cfg.normalized:
        raise RunError(f"{where}: not with [normalize] (the statistics would be those of the "
                       "demonstrations, not of training)")


def pretrain(model: Any, cfg: RunConfig, seed: int, log: Callable[[str], None] = print,
             stop: Callable[[], bool] = lambda: False, out: Path | None = None
             ) -> dict[str, Any]:
    """Fit `model`'s actor to `cfg.train.imitate`'s demonstrator by DAgger, then its critic to
    the returns of the policy's own flights; what was done, for the run's metadata (the data
    to `out / DATASET` for `keep`). KeyboardInterrupt at the next episode or pass once `stop()`."""
    import torch  # heavy, and only a training's

    name = cfg.train["imitate"]
    episodes, rounds = int(cfg.train["imitate_episodes"]), int(cfg.train["imitate_rounds"])
    gamma = float(cfg.ppo_kwargs()["gamma"])
    env = cfg.make_env()  # the evaluation episodes: no training-only curriculum to time against
    demo = DEMONSTRATORS[name].start
    policy = model.policy
    scale = _scale(env.action_space)
    first = SEED_BASE + 10_000 * (seed % 100_000)

    def fly(k: int, learner: bool, sampled: bool = False) -> tuple[list, list, list, bool]:
        # `sampled`: the policy's actions drawn with its exploration noise, as PPO will fly it
        if stop():
            raise KeyboardInterrupt
        obs, info = env.reset(seed=first + k)
        teacher = demo(env)
        states, labels, rewards, done = [], [], [], False
        while not done:
            label = teacher(info)
            states.append(obs)
            labels.append(label)
            action = (policy.predict(obs, deterministic=not sampled)[0] if learner else label)
            obs, reward, terminated, truncated, info = env.step(action)
            rewards.append(float(reward))
            done = terminated or truncated
        return states, labels, rewards, bool(info.get("success", False))

    actor_loss = functools.partial(_actor_loss, policy, scale)

    def critic_loss(x: Any, y: Any) -> Any:
        return ((policy.predict_values(x).flatten() - y) ** 2).mean()

    states: list = []
    labels: list = []
    record: dict[str, Any] = {"demonstrator": name, "episodes": episodes, "rounds": rounds,
                              "first_episode_seed": first, "rounds_success": []}
    k = 0
    policy.set_training_mode(False)
    for r in range(rounds + 2):  # the demonstrator, `rounds` of DAgger, the critic's flights
        flights = [fly(k + i, learner=r > 0, sampled=r == rounds + 1)
                   for i in range(episodes)]
        k += episodes
        success = sum(f[3] for f in flights)
        if r > 0:
            record["rounds_success"].append(success)
        if r == rounds + 1:  # the policy's own flights, noise and all: the critic's returns
            x = np.asarray([s for f in flights for s in f[0]], np.float32)
            target = np.asarray([g for f in flights for g in _returns(f[2], gamma)], np.float32)
            head = getattr(policy, "value_net", None)
            if isinstance(head, torch.nn.Linear):  # start from the mean return, fit the rest
                with torch.no_grad():
                    head.bias.fill_(float(target.mean()))
            _fit(policy, x, target, critic_loss, CRITIC_EPOCHS, stop)
            with torch.no_grad():
                loss = float(critic_loss(torch.as_tensor(x), torch.as_tensor(target)))
            explained = 1.0 - loss / max(float(target.var()), 1e-12)
            record["critic_mse"] = round(loss, 4)
            record["critic_explained_variance"] = round(explained, 4)
            log(f"imitation: the policy, with its noise, succeeds in {success} of {episodes}; "
                f"critic fitted to {len(x):,} returns (mse {loss:.3g}, explained variance "
                f"{explained:.3f})")
            break
        for f in flights:
            states += f[0]
            labels += f[1]
        loss = _fit(policy, np.asarray(states, np.float32), np.asarray(labels, np.float32),
                    actor_loss, EPOCHS, stop)
        who = "the demonstrator" if r == 0 else "the policy"
        log(f"imitation round {r} of {rounds}: {who} succeeds in {success} of {episodes}; actor "
            f"fitted to {len(states):,} labelled states (mse {loss:.3g})")
    record["labelled_states"] = len(states)
    _save_dataset(out, cfg, states, labels)
    return record


def _weight(cfg: RunConfig) -> float:
    """λ of `train.imitate_keep`: 0 when PPO trains alone after the imitation."""
    return float(cfg.train.get("imitate_keep", 0.0))


def _falls(cfg: RunConfig) -> bool:
    """Whether λ falls linearly to 0 over the run (`train.imitate_keep_schedule`)."""
    return cfg.train.get("imitate_keep_schedule", "constant") == "linear"


def _save_dataset(out: Path | None, cfg: RunConfig, states: list, labels: list) -> None:
    """Keep the labelled states in the run folder when PPO goes on using them (`keep`)."""
    if out is not None and _weight(cfg) > 0:
        np.savez(out / DATASET, states=np.asarray(states, np.float32),
                 labels=np.asarray(labels, np.float32))


def require_data(cfg: RunConfig, run: Path) -> None:
    """A RunError naming the file if a run that keeps the imitation (`imitate_keep` > 0) has
    lost its labelled states: checked before a resume writes anything."""
    if _weight(cfg) > 0 and not (run / DATASET).is_file():
        raise _data_error(run / DATASET, "missing")


def _data_error(path: Path, why: str) -> RunError:
    return RunError(f"{path}: {why}; train.imitate_keep needs the imitation's labelled states, "
                    "written when the run imitated (train it again)")


def keep(model: Any, cfg: RunConfig, run: Path) -> None:
    """With `train.imitate_keep` λ > 0, make each of PPO's gradient steps also descend λ × the
    actor's imitation loss (λ × SB3's remaining progress with `imitate_keep_schedule` "linear")
    on a random minibatch of the run's DAgger data (`run / DATASET`), in a pre-step hook of the
    policy's optimizer registered after any clip of it; the minibatches come from torch's
    generator, which checkpoints save, so a resumed run draws on as it would have. Call once
    per model, after building or loading it."""
    import torch  # heavy, and only a training's

    weight = _weight(cfg)
    if weight <= 0:
        return
    optimiser = model.policy.optimizer
    if getattr(optimiser, "_jsbsim_mxs_imitate_keep", False):
        return
    require_data(cfg, run)
    try:
        with np.load(run / DATASET) as data:
            x, y = torch.as_tensor(data["states"]), torch.as_tensor(data["labels"])
    except (OSError, KeyError, ValueError) as exc:
        raise _data_error(run / DATASET, f"unreadable ({exc})") from None
    policy, batch = model.policy, int(cfg.ppo_kwargs()["batch_size"])
    scale, falls = _scale(model.action_space), _falls(cfg)

    def add_imitation(_optimiser: Any, _args: Any, _kwargs: Any) -> None:
        # SB3's progress, 1 at the start of learn() and 0 at its total (a resume's total too)
        now = weight * (model._current_progress_remaining if falls else 1.0)
        idx = torch.randint(len(x), (batch,))  # drawn even at λ 0: the same stream either way
        with torch.enable_grad():
            loss = _actor_loss(policy, scale, x[idx], y[idx])
            (now * loss).backward()
        logger = getattr(model, "_logger", None)  # set up by learn()
        if logger is not None:
            logger.record_mean("train/imitation_loss", float(loss.detach()))
            logger.record("train/imitation_weight", now)

    optimiser.register_step_pre_hook(add_imitation)
    optimiser._jsbsim_mxs_imitate_keep = True


def _scale(space: Any) -> Any:
    """Each action's half-range, the unit of the imitation loss."""
    import torch  # heavy, and only a training's

    return torch.as_tensor(np.maximum(np.abs(space.low), np.abs(space.high)),
                           dtype=torch.float32)


def _actor_loss(policy: Any, scale: Any, x: Any, y: Any) -> Any:
    """The mean squared difference of the actor's mean action at states `x` from labels `y`,
    each action divided by its half-range."""
    return (((policy.get_distribution(x).distribution.mean - y) / scale) ** 2).mean()


def _returns(rewards: list[float], gamma: float) -> list[float]:
    """The discounted return from each step of one episode."""
    g, out = 0.0, []
    for reward in reversed(rewards):
        g = reward + gamma * g
        out.append(g)
    return out[::-1]


def _fit(policy: Any, x: np.ndarray, y: np.ndarray, loss_of: Callable[[Any, Any], Any],
         epochs: int, stop: Callable[[], bool]) -> float:
    """Minimise `loss_of(x, y)` over `policy`'s weights with Adam in minibatches; the mean loss
    of the last pass."""
    import torch  # heavy, and only a training's

    optimiser = torch.optim.Adam(policy.parameters(), lr=LEARNING_RATE)
    xt, yt = torch.as_tensor(x), torch.as_tensor(y)
    total = 0.0
    for _ in range(epochs):
        if stop():
            raise KeyboardInterrupt
        total = 0.0
        order = torch.randperm(len(xt))  # torch's generator, seeded by the run
        for i in range(0, len(xt), MINIBATCH):
            idx = order[i:i + MINIBATCH]
            loss = loss_of(xt[idx], yt[idx])
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            total += float(loss.detach()) * len(idx)
    return total / len(xt)
