"""Environments: ``make_env`` for one copy, ``make_vec_env`` for ``num_envs`` copies, and the checks a config
must pass before a run starts (the id exists, the action space is discrete)."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

import gymnasium as gym

from dqnlab.config import ConfigError, EnvConfig
from dqnlab.envs import crowdnav, qwop
from dqnlab.envs.metrics import evals_columns, families_for, metrics_columns
from dqnlab.envs.stats import EpisodeStats

qwop.register()
crowdnav.register()

__all__ = ["EpisodeStats", "families_for", "metrics_columns", "evals_columns", "make_env", "make_vec_env",
           "check_env", "check_env_id", "inspect_env", "register_ale", "require_next_step_autoreset"]


def register_ale() -> bool:
    """Register ale-py's ALE/... ids with Gymnasium where ale-py is installed (the atari extra); False if not."""
    try:
        import ale_py
    except ImportError:
        return False
    gym.register_envs(ale_py)
    return True


def _register_ale(env_id: str) -> None:
    """ALE/... ids are registered by ale-py (the atari extra), imported only when such an id is asked for."""
    if env_id in gym.registry or not env_id.startswith("ALE/"):
        return
    if not register_ale():
        raise ConfigError(f"env.id = {env_id!r}: Atari needs ale-py, which is not installed here "
                          "(pip install 'dqnlab[atari]')")


def _spec(env_id: str) -> gym.envs.registration.EnvSpec:
    """The spec of ``env_id``; ``module:id`` (as ``gymnasium.make`` takes it) imports ``module`` first, which
    registers ``id``: how an environment of your own is named in a config or on the command line."""
    module, _, env_id = env_id.rpartition(":")
    if module:
        try:
            importlib.import_module(module)
        except ImportError as err:
            raise ConfigError(f"env.id = {module + ':' + env_id!r}: the module {module!r} that should register "
                              f"{env_id!r} cannot be imported ({err})") from None
    _register_ale(env_id)
    try:
        return gym.spec(env_id)
    except gym.error.Error as err:
        known = sorted(k for k in gym.registry if "/" not in k or k.startswith("dqnlab/"))
        raise ConfigError(
            f"env.id = {env_id!r}: unknown environment ({err}). Known ids include: "
            + ", ".join(known[:40])
            + (", ..." if len(known) > 40 else "")
        ) from None


def check_env_id(env_id: str) -> None:
    """ConfigError (with close matches) unless ``env_id`` is a registered id; makes nothing."""
    _spec(env_id)


def make_env(cfg: EnvConfig, render_mode: str | None = None, **extra: Any) -> gym.Env:
    """One copy of the configured environment."""
    _spec(cfg.id)
    kwargs = {**cfg.kwargs, **extra}
    if render_mode is not None:
        kwargs["render_mode"] = render_mode
    if cfg.atari is not None:
        return _atari(cfg, kwargs)
    try:
        env = gym.make(cfg.id, **kwargs)
    except TypeError as err:
        raise ConfigError(f"env.kwargs = {cfg.kwargs!r}: {cfg.id} does not accept them ({err})") from None
    except gym.error.DependencyNotInstalled as err:
        raise ConfigError(f"env.id = {cfg.id!r}: needs a package that is not installed here ({err})") from None
    except Exception as err:  # noqa: BLE001 - whatever the environment's constructor rejects
        raise ConfigError(f"env = {cfg.id!r} with kwargs {cfg.kwargs!r}: the environment cannot be made "
                          f"({type(err).__name__}: {err})") from None
    return _discretized(env, cfg)


def _atari(cfg: EnvConfig, kwargs: dict[str, Any]) -> gym.Env:
    """``env.atari``: the emulator without its own frame skip, then Gymnasium's AtariPreprocessing (no-op starts,
    frame skip with the last two frames max-pooled, grey, resized) and FrameStackObservation (reset padding: the
    first frame repeated). Reward clipping and the life-loss terminal are the run loop's
    (``dqnlab.training.rewards``): what is learned changes, the episode and its logged return stay the game's."""
    a = cfg.atari
    kwargs = {"frameskip": 1, "repeat_action_probability": a.sticky_actions,
              "full_action_space": a.full_action_space, **kwargs}
    try:
        env = gym.make(cfg.id, **kwargs)
        env = gym.wrappers.AtariPreprocessing(env, noop_max=a.noop_max, frame_skip=a.frame_skip,
                                              screen_size=a.screen_size, grayscale_obs=True, scale_obs=False)
    except TypeError as err:
        raise ConfigError(f"env.kwargs = {cfg.kwargs!r}: {cfg.id} does not accept them ({err})") from None
    except (ValueError, gym.error.Error) as err:
        raise ConfigError(f"env.atari: {cfg.id} cannot be preprocessed so ({err})") from None
    return gym.wrappers.FrameStackObservation(env, a.frame_stack, padding_type="reset")


def _discretized(env: gym.Env, cfg: EnvConfig) -> gym.Env:
    """``env.discretize``: the Box action space as a Discrete one (``wrappers.DiscreteActions``)."""
    if cfg.discretize is None:
        return env
    from dqnlab.envs.wrappers import DiscreteActions

    try:
        return DiscreteActions(env, cfg.discretize)
    except ValueError as err:
        env.close()
        raise ConfigError(f"{err} ({cfg.id})") from None


def make_vec_env(cfg: EnvConfig, num_envs: int | None = None) -> gym.vector.VectorEnv:
    """``num_envs`` copies through Gymnasium's vector API; the environment's own vector entry point where it has
    one (CartPole steps all copies in one NumPy call), otherwise a synchronous or asynchronous vector env."""
    spec = _spec(cfg.id)
    n = cfg.num_envs if num_envs is None else num_envs
    mode = cfg.vectorization
    if cfg.atari is not None:  # copies of the wrapped env built by make_env
        vec = gym.vector.AsyncVectorEnv if mode == "async" else gym.vector.SyncVectorEnv
        return vec([lambda: make_env(cfg) for _ in range(n)])
    if mode == "auto":
        mode = "vector_entry_point" if spec.vector_entry_point is not None else "sync"
    if cfg.discretize is not None:  # a wrapper per copy: the copies are stepped one by one
        mode = "async" if mode == "async" else "sync"
        return gym.make_vec(cfg.id, num_envs=n, vectorization_mode=mode, wrappers=[lambda e: _discretized(e, cfg)],
                            **cfg.kwargs)
    try:
        return gym.make_vec(cfg.id, num_envs=n, vectorization_mode=mode, **cfg.kwargs)
    except TypeError as err:
        if mode != "vector_entry_point":
            raise ConfigError(f"env.kwargs = {cfg.kwargs!r}: {cfg.id} does not accept them ({err})") from None
        # The vector entry point may not take every kwarg of the single env: fall back to copies.
        return gym.make_vec(cfg.id, num_envs=n, vectorization_mode="sync", **cfg.kwargs)


def check_env(cfg: EnvConfig) -> tuple[gym.Space, int]:
    """The single observation space and the number of actions, or ConfigError if the run cannot use the env."""
    space, n, _ = inspect_env(cfg)
    return space, n


def inspect_env(cfg: EnvConfig, ask: Callable[[gym.Env], Any] | None = None) -> tuple[gym.Space, int, Any]:
    """``check_env``'s answer and ``ask(env)`` of the same env (None without ``ask``): what else a run must learn
    of one copy (``masks.single_source``: where it gives its action masks) from the env it makes anyway."""
    env = make_env(cfg)
    try:
        if not isinstance(env.action_space, gym.spaces.Discrete):
            raise ConfigError(
                f"env.id = {cfg.id!r}: its action space is {env.action_space}, but DQN needs a discrete one "
                "(gymnasium.spaces.Discrete); a continuous one can be made discrete with env.discretize (bins "
                "per dimension, e.g. 3, or a list of actions)"
            )
        if not isinstance(env.observation_space, gym.spaces.Box):
            raise ConfigError(
                f"env.id = {cfg.id!r}: its observation space is {env.observation_space}; dqnlab needs a Box"
            )
        return env.observation_space, int(env.action_space.n), None if ask is None else ask(env)
    finally:
        env.close()


def require_next_step_autoreset(envs: gym.vector.VectorEnv) -> None:
    """The run loop skips the transition across a reset the way Gymnasium 1.x's default (NEXT_STEP) autoreset
    makes it: the step after an episode's end returns the first observation of the next one."""
    mode = envs.metadata.get("autoreset_mode", gym.vector.AutoresetMode.NEXT_STEP)
    if mode != gym.vector.AutoresetMode.NEXT_STEP:
        raise ConfigError(f"env.id: vector autoreset mode {mode} is not supported; dqnlab needs NEXT_STEP")
