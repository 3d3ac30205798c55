"""The run configuration: pydantic models, YAML load/dump, presets and ``--set`` overrides.

One ``RunConfig`` describes a run completely (the resolved config is written into the run folder and into every
checkpoint). Every error a user can make in a config is caught here, before anything runs, as a ``ConfigError``
whose message names the field, the value and what is allowed.
"""

from __future__ import annotations

import copy
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator


class ConfigError(ValueError):
    """A config that cannot run. The message is meant for the user, as is."""


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_assignment=True)


class AtariConfig(_Section):
    """The DQN papers' Atari preprocessing (Gymnasium's AtariPreprocessing and FrameStackObservation over ale-py).
    The defaults are Mnih et al. 2015 (Nature) and Machado et al. 2018 for sticky actions."""

    noop_max: int = Field(30, ge=0, description="up to this many no-op actions at each reset")
    frame_skip: int = Field(4, ge=1, description="emulator frames per action (the last two max-pooled)")
    screen_size: int = Field(84, ge=8, le=210, description="observation frames are resized to this square")
    frame_stack: int = Field(4, ge=1, le=16, description="frames stacked into one observation")
    terminal_on_life_loss: bool = Field(
        False, description="a lost life is learned as a terminal (no bootstrap); the game and its logged return "
        "go on to the real game over")
    clip_rewards: bool = Field(True, description="learn from the sign of the reward (-1, 0, 1); the logged "
                               "returns keep the game's score")
    sticky_actions: float = Field(0.0, ge=0.0, lt=1.0, description="repeat_action_probability of the emulator "
                                  "(0: the Nature setting; Machado et al. 2018 recommend 0.25)")
    full_action_space: bool = Field(False, description="all 18 actions instead of the game's minimal set")


class EnvConfig(_Section):
    """Which environment to train on, and how many copies to step at once."""

    id: str = Field("CartPole-v1", description="Gymnasium environment id, e.g. CartPole-v1")
    kwargs: dict[str, Any] = Field(default_factory=dict, description="keyword arguments of gymnasium.make")
    num_envs: int = Field(1, ge=1, le=1024, description="copies stepped together through Gymnasium's vector API")
    vectorization: Literal["auto", "sync", "async"] = Field(
        "auto", description="auto: the environment's own vector entry point where it has one, else sync"
    )
    terminal_reward: float | None = Field(
        None, description="the reward learned from an episode's terminating step (study 000: 0); the logged "
        "returns keep the environment's own")
    discretize: int | list[list[float]] | None = Field(
        None, description="a continuous (Box) action space made discrete: bins per dimension (all combinations) "
        "or a list of actions")
    reward: Literal["env", "study2-speed"] = Field(
        "env", description="env: the environment's reward; study2-speed: study 002's MountainCar-v0 reward, "
        "|velocity| per step, and 10 in place of it on the step that reaches the flag (the logged return stays "
        "the environment's)")
    time_limit_terminal: bool = Field(
        False, description="learn the time limit's truncation as a termination, without bootstrapping (old Gym's "
        "done, as study 002's code had it); env.terminal_reward then applies on that step too. false: truncation "
        "bootstraps from the last state")

    atari: AtariConfig | None = Field(
        None, description="Atari preprocessing for an ALE/... id (needs the atari extra: pip install "
        "'dqnlab[atari]')")
    action_mask: Literal["auto", "off"] = Field(
        "auto", description="legal actions: auto uses the environment's masks where it gives them "
        "(info['action_mask'] or an action_masks() method): acting, evaluation and the targets' max and argmax "
        "then consider legal actions only; off ignores them")

    @field_validator("action_mask", mode="before")
    @classmethod
    def _mask_words(cls, value: Any) -> Any:
        """YAML reads a bare off / on as a bool: off is 'off', on is 'auto'."""
        if isinstance(value, bool):
            return "auto" if value else "off"
        return value

    @model_validator(mode="after")
    def _reward_fits_env(self) -> EnvConfig:
        if self.reward == "study2-speed" and self.id != "MountainCar-v0":
            raise ValueError(f"env.reward = 'study2-speed' is study 002's MountainCar-v0 reward; env.id is "
                             f"{self.id!r} (allowed there: 'env')")
        return self


NET_FAMILIES = ("mlp", "cnn", "conv1d")
# The source studies' networks, by name (net.name); any field given beside the name overrides the preset's.
NET_PRESETS: dict[str, dict[str, Any]] = {
    # study 000: a trunk of 10-10 relu, then per action a hidden layer of 10 relu -> 1
    "study0-heads": {"family": "mlp", "hidden": [10, 10], "head": "per-action", "head_hidden": [10]},
    # study 000: state and one-hot action in, one value out; same widths
    "study0-in-input": {"family": "mlp", "hidden": [10, 10, 10], "head": "action-in-input"},
    # study 000: state in, one output per action; same widths
    "study0-in-output": {"family": "mlp", "hidden": [10, 10, 10], "head": "shared"},
    # study 002's text: networks A, B, C; relu is named from the second hidden layer on, so the first is linear
    # (A, of one hidden layer, is then a linear network); C with dropout 0.2 after each hidden layer
    "study2-a": {"family": "mlp", "hidden": [24], "head": "shared", "activations": ["linear"]},
    "study2-b": {"family": "mlp", "hidden": [24, 24], "head": "shared", "activations": ["linear", "relu"]},
    "study2-c": {"family": "mlp", "hidden": [12, 24, 48, 24, 12], "head": "shared", "dropout": 0.2,
                 "activations": ["linear", "relu", "relu", "relu", "relu"]},
    # study 002's code (the commit of its result figures): the first hidden layer a Keras Dense without
    # activation (linear) in every network; C as 24-36-48-36-24 with its dropout commented out
    "study2code-a": {"family": "mlp", "hidden": [24], "head": "shared", "activations": ["linear"]},
    "study2code-b": {"family": "mlp", "hidden": [24, 24], "head": "shared", "activations": ["linear", "relu"]},
    "study2code-c": {"family": "mlp", "hidden": [24, 36, 48, 36, 24], "head": "shared",
                     "activations": ["linear", "relu", "relu", "relu", "relu"]},
    # study 003: 100 LIDAR ranges -> 300 -> 300 -> 21, with L2 weight regularisation
    "study3-lidar": {"family": "mlp", "hidden": [300, 300], "head": "shared", "weight_decay": 1e-4},
    # Mnih et al. 2015 (Nature): 32 8x8/4, 64 4x4/2, 64 3x3/1, 512
    "nature-cnn": {"family": "cnn", "cnn": "nature", "head": "shared"},
    # Long et al. 2018's scan stack: scans as channels of a 1D conv over 100 beams (32 k5 s2, 32 k3 s2, circular),
    # the goal and velocity features joined after it, 256 relu -> one output per action
    "lidar-conv1d": {"family": "conv1d", "conv1d_beams": 100, "conv1d_layers": [[32, 5, 2], [32, 3, 2]],
                     "hidden": [256], "head": "shared"},
    # Long et al. 2018's whole network: the same convolutions, 256 relu on the scans' features alone, then the goal
    # and velocity joined, 128 relu -> one output per action
    "lidar-conv1d-long": {"family": "conv1d", "conv1d_beams": 100, "conv1d_layers": [[32, 5, 2], [32, 3, 2]],
                          "conv1d_dense": [256], "hidden": [128], "head": "shared"},
}


class NetConfig(_Section):
    """The Q-network. Every network maps obs[B, ...] -> q[B, A]."""

    name: str = Field("mlp", description="a family (mlp, cnn, conv1d) or a named network (study2-b, nature-cnn, "
                      "lidar-conv1d, ...)")
    family: Literal["mlp", "cnn", "conv1d"] = Field("mlp", description="set by net.name")
    hidden: list[int] = Field(default_factory=lambda: [64, 64], description="hidden layer widths (mlp trunk; "
                              "conv1d: the dense layers after the convolutions)")
    activation: Literal["relu", "tanh", "elu", "gelu", "silu"] = Field(
        "relu", description="the hidden layers' activation (and the heads'), unless net.activations says per layer")
    activations: list[Literal["linear", "relu", "tanh", "elu", "gelu", "silu"]] | None = Field(
        None, description="one activation per net.hidden layer, input side first (linear: none), e.g. [linear, "
        "relu] for study 002's networks; null: net.activation for every layer. The heads' own hidden layers "
        "(net.head_hidden) keep net.activation")
    head: Literal["shared", "per-action", "action-in-input", "dueling"] = Field(
        "shared", description="shared: one output per action; per-action: a hidden layer of its own per action "
        "(000); action-in-input: Q(s, a) from state and one-hot action (000); dueling: V(s) + A(s, a) - mean A")
    head_hidden: list[int] = Field(default_factory=list, description="per-action / dueling: widths in each head")
    dropout: float = Field(0.0, ge=0.0, lt=1.0, description="after each hidden layer while learning; off when "
                           "acting and computing targets")
    cnn: Literal["nature", "small"] = Field("nature", description="cnn: the Nature DQN, or a small one for crops")
    conv1d_beams: int | None = Field(None, ge=1, description="conv1d: beams per scan (CrowdNav: env num_beams); "
                                     "null: from the observation size and conv1d_scans")
    conv1d_scans: int | None = Field(None, ge=1, description="conv1d: scans stacked (CrowdNav: env lidar_history); "
                                     "null: from the observation size and conv1d_beams")
    conv1d_extra: int = Field(5, ge=0, description="conv1d: features after the scans, joined after the convolutions "
                              "(CrowdNav: 5, the goal and the robot's velocity)")
    conv1d_layers: list[tuple[int, int, int]] = Field(
        default_factory=lambda: [(32, 5, 2), (32, 3, 2)], description="conv1d: (channels, odd kernel, stride) "
        "per layer, circular padding over the beams (a 360-degree scan has no edge)")
    conv1d_dense: list[int] = Field(
        default_factory=list, description="conv1d: dense layers on the convolutions' flat features alone, before "
        "the extra features join them (Long et al. 2018: [256], then net.hidden [128] on the join); empty: the "
        "extra features join the flat convolution features directly")
    weight_decay: float = Field(0.0, ge=0.0, description="L2 weight regularisation (003), by the optimizer")
    noisy: bool = Field(False, description="noisy networks (Fortunato et al. 2018): the head's linear layers "
                        "(and a cnn's dense layer) get learned factorised Gaussian noise, resampled every act and "
                        "every batch, off in evaluation; exploration then needs no epsilon (explore.start=end=0)")
    noisy_sigma0: float = Field(0.5, gt=0.0, le=10.0, description="noisy: the initial noise scale sigma0 (the "
                                "paper's 0.5; sigma starts at sigma0 / sqrt(inputs))")

    @model_validator(mode="before")
    @classmethod
    def _apply_named_network(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        name = data.get("name", "mlp")
        if not isinstance(name, str):
            return data
        if name not in NET_PRESETS and name not in NET_FAMILIES:
            raise ValueError(f"net.name = {name!r}: allowed are the families {', '.join(NET_FAMILIES)} and the "
                             f"named networks {', '.join(NET_PRESETS)}")
        preset = NET_PRESETS.get(name, {"family": name})
        if "family" in data and data["family"] != preset["family"]:
            raise ValueError(f"net.family = {data['family']!r} contradicts net.name = {name!r}")
        named = preset.get("activations")
        hidden = data.get("hidden")
        if named and "activations" not in data and isinstance(hidden, list) and len(hidden) != len(named):
            raise ValueError(f"net.hidden = {hidden} has {len(hidden)} layers, and net.name = {name!r} gives "
                             f"net.activations = {named} for {len(named)}: give net.activations as well (one per "
                             "layer, e.g. [linear, relu, ...]), or null for net.activation everywhere")
        return {**preset, **data}

    @model_validator(mode="after")
    def _consistent(self) -> NetConfig:
        for width in [*self.hidden, *self.head_hidden]:
            if width < 1:
                raise ValueError(f"every hidden width must be >= 1, got {self.hidden} / {self.head_hidden}")
        if self.family == "cnn" and self.head == "action-in-input":
            raise ValueError("net.head = 'action-in-input' is for vector observations; with a cnn use "
                             "'shared', 'per-action' or 'dueling'")
        if self.family == "conv1d" and self.head == "action-in-input":
            raise ValueError("net.head = 'action-in-input' is not built on a conv1d trunk; use 'shared', "
                             "'per-action' or 'dueling'")
        if any(w < 1 for w in self.conv1d_dense):
            raise ValueError(f"net.conv1d_dense = {self.conv1d_dense}: every width must be at least 1")
        for layer in self.conv1d_layers:
            channels, kernel, stride = layer
            if channels < 1 or stride < 1 or kernel < 1 or kernel % 2 == 0:
                raise ValueError(f"net.conv1d_layers: {list(layer)} must be (channels >= 1, an odd kernel >= 1, "
                                 f"stride >= 1); got {[list(x) for x in self.conv1d_layers]}")
        if self.activations is not None:
            if self.family == "cnn":
                raise ValueError(f"net.activations = {self.activations} sets net.hidden's layers (mlp, conv1d); "
                                 "net.family = 'cnn' has none: allowed with cnn: null")
            if len(self.activations) != len(self.hidden):
                raise ValueError(f"net.activations = {self.activations}: one per net.hidden layer, and net.hidden "
                                 f"= {self.hidden} has {len(self.hidden)} (allowed: a list of {len(self.hidden)}, "
                                 "or null)")
        if self.noisy and self.head not in ("shared", "dueling"):
            raise ValueError(f"net.noisy = true needs a head of linear layers: net.head = {self.head!r}; allowed "
                             "with noisy: 'shared', 'dueling'")
        return self

    @property
    def layer_activations(self) -> list[str]:
        """The activation of each net.hidden layer, input side first."""
        return list(self.activations) if self.activations is not None else [self.activation] * len(self.hidden)


class AgentConfig(_Section):
    """How the agent learns: targets, loss, optimizer, target network."""

    gamma: float = Field(0.99, ge=0.0, le=1.0, description="discount factor")
    lr: float = Field(1e-3, gt=0.0, le=10.0, description="learning rate")
    optimizer: Literal["adam", "rmsprop"] = "adam"
    adam_eps: float = Field(1e-8, gt=0.0, description="epsilon of Adam / RMSprop")
    loss: Literal["mse", "huber"] = "huber"
    huber_delta: float = Field(1.0, gt=0.0)
    double: bool = Field(True, description="Double DQN: the online net picks the next action, the target rates it")
    target: Literal["td", "nstep", "mc"] = Field(
        "td", description="td: one-step Bellman target; nstep: n-step returns (agent.n_step); mc: the discounted "
        "return of the rest of the episode (study 000), stored when the episode ends")
    n_step: int = Field(3, ge=1, le=1000, description="nstep: the window")
    target_update: Literal["hard", "polyak", "episode"] = Field(
        "hard", description="hard: copy the online weights every agent.target_update_interval gradient steps; "
        "polyak: a soft step every gradient step (agent.tau); episode: copy them when a training episode ends "
        "(study 002's code), after that step's gradient steps; with several env copies, once per vector step in "
        "which any episode ended")
    target_update_interval: int = Field(
        500, ge=1, description="hard: copy the online weights every this many gradient steps"
    )
    tau: float = Field(0.005, gt=0.0, le=1.0, description="polyak: target <- tau * online + (1 - tau) * target")
    max_grad_norm: float | None = Field(10.0, gt=0.0, description="clip the gradient norm; null: no clipping")
    munchausen: bool = Field(False, description="Munchausen DQN (Vieillard et al. 2020): the soft target of "
                             "pi = softmax(q_target / tau) plus the scaled, clipped log-policy of the action taken; "
                             "one-step (agent.target = 'td') and without agent.double (the soft target has no "
                             "argmax)")
    munchausen_alpha: float = Field(0.9, ge=0.0, le=1.0, description="munchausen: the scale of the log-policy "
                                    "bonus (the paper's 0.9)")
    munchausen_tau: float = Field(0.03, gt=0.0, description="munchausen: the entropy temperature (the paper's "
                                  "0.03)")
    munchausen_clip: float = Field(-1.0, lt=0.0, description="munchausen: l0, the lower clip of tau log pi "
                                   "(the paper's -1)")

    # distributional values (agent/distributional.py); the greedy action is always the argmax of the mean
    distributional: Literal["none", "c51", "qr", "iqn"] = Field(
        "none", description="none: one Q per action; c51: a categorical distribution on agent.atoms fixed atoms "
        "(Bellemare et al. 2017); qr: agent.quantiles quantiles (Dabney et al. 2018a); iqn: quantiles at sampled "
        "fractions tau (Dabney et al. 2018b). qr and iqn use the quantile Huber loss, kappa = agent.huber_delta")
    atoms: int = Field(51, ge=2, le=1001, description="c51: atoms of the support")
    v_min: float = Field(-10.0, description="c51: the support's lowest value")
    v_max: float = Field(10.0, description="c51: the support's highest value")
    quantiles: int = Field(200, ge=1, le=10_000, description="qr: quantiles per action")
    iqn_taus: int = Field(64, ge=1, le=10_000, description="iqn: fractions sampled for the online net (N)")
    iqn_target_taus: int = Field(64, ge=1, le=10_000, description="iqn: fractions for the target net (N')")
    iqn_act_taus: int = Field(32, ge=1, le=10_000, description="iqn: fractions whose mean picks an action (K)")
    iqn_embedding: int = Field(64, ge=1, le=4096, description="iqn: cosines embedding each fraction")

    # learning from demonstrations (Hester et al. 2018, DQfD): the large-margin supervised term
    demo_margin: float = Field(0.0, ge=0.0, description="the weight of DQfD's large-margin loss on the replay's "
                               "demonstrations (replay.demonstrations): max_a [Q(s, a) + l(a_E, a)] - Q(s, a_E), "
                               "averaged over the batch (0 for the agent's own transitions); 0: off")
    demo_margin_l: float = Field(0.8, gt=0.0, description="demo_margin: l(a_E, a), the margin by which the "
                                 "demonstrator's action a_E must beat every other (the paper's 0.8)")

    @model_validator(mode="after")
    def _munchausen_fits(self) -> AgentConfig:
        if self.munchausen and self.target != "td":
            raise ValueError(f"agent.munchausen = true is the paper's one-step target; agent.target = "
                             f"{self.target!r} (allowed with munchausen: 'td')")
        if self.munchausen and self.double:
            raise ValueError("agent.munchausen = true replaces the max (and Double DQN's argmax) by the soft "
                             "target: set agent.double = false (agent.double = true is not allowed with munchausen)")
        return self

    @model_validator(mode="after")
    def _distributional_fits(self) -> AgentConfig:
        kind = self.distributional
        if kind == "c51" and not self.v_min < self.v_max:
            raise ValueError(f"agent.v_min ({self.v_min}) must be < agent.v_max ({self.v_max}) for c51")
        if kind != "none" and self.loss == "mse":
            own = ("the cross-entropy of the projected target distribution" if kind == "c51"
                   else "the quantile Huber loss, kappa = agent.huber_delta")
            raise ValueError(f"agent.loss = 'mse' with agent.distributional = {kind!r}: {kind} learns by {own}; "
                             "allowed: agent.loss = 'huber' (the default)")
        if kind != "none" and self.munchausen:
            raise ValueError(f"agent.munchausen = true with agent.distributional = {kind!r}: Munchausen's soft "
                             "target is written for one value per action; allowed with munchausen: "
                             "agent.distributional = 'none'")
        return self


class ReplayConfig(_Section):
    """The replay memory."""

    capacity: int = Field(50_000, ge=1, le=100_000_000, description="transitions kept")
    batch_size: int = Field(64, ge=1, description="transitions per gradient step")
    kind: Literal["uniform", "prioritized"] = Field(
        "uniform", description="prioritized: proportional to |TD error|^alpha (Schaul et al. 2016)")
    alpha: float = Field(0.6, ge=0.0, le=1.0, description="prioritized: how much the priorities count")
    beta: float = Field(0.4, ge=0.0, le=1.0, description="prioritized: importance-weight exponent at the start, "
                        "annealed to 1 over the run's gradient steps")
    priority_eps: float = Field(1e-6, gt=0.0, description="prioritized: added to |TD| so none is never drawn")
    frames: bool | None = Field(
        None, description="keep pixel stacks (k, H, W) as single frames, each stored once (about 2k times less "
        "memory); null: yes for uint8 observations of shape (k, H, W) with k <= 16")
    demonstrations: int = Field(
        0, ge=0, le=100_000, description="episodes of a reference planner of the environment, stored in the replay "
        "before the run's first step (learning from demonstrations; dqnlab/CrowdNav-v0's planners, "
        "replay.demonstrator); 0: none")
    demonstrator: str = Field("clairvoyant", description="replay.demonstrations: the planner that plays them "
                              "(dqnlab/CrowdNav-v0: clairvoyant, cv-mpc, straight, stand)")


class ExploreConfig(_Section):
    """Epsilon-greedy exploration and its schedule."""

    schedule: Literal["linear", "per_episode", "per_update", "per_step"] = Field(
        "linear",
        description="linear: start -> end over `steps` env steps; per_episode / per_update / per_step: times "
        "`decay` after every episode / gradient step / env step (per_step from the first step, before learning "
        "starts: study 002's code divides by 1.0003 per env step)",
    )
    start: float = Field(1.0, ge=0.0, le=1.0)
    end: float = Field(0.05, ge=0.0, le=1.0, description="the floor")
    steps: int = Field(10_000, ge=1, description="linear: env steps from start to end")
    decay: float = Field(0.995, gt=0.0, le=1.0, description="per_episode / per_update / per_step: the factor")
    eval_epsilon: float = Field(0.0, ge=0.0, le=1.0, description="epsilon while evaluating (0: greedy)")

    @model_validator(mode="after")
    def _floor_below_start(self) -> ExploreConfig:
        if self.end > self.start:
            raise ValueError(f"explore.end ({self.end}) must be <= explore.start ({self.start})")
        return self


class TrainConfig(_Section):
    """The run loop: budget, cadence, evaluation, early stop, checkpoints."""

    total_steps: int = Field(50_000, ge=1, description="env steps (transitions) to collect")
    learning_starts: int = Field(1_000, ge=0, description="env steps before the first gradient step")
    train_freq: int = Field(1, ge=1, description="env steps between rounds of gradient steps")
    gradient_steps: int = Field(1, ge=1, description="gradient steps per round")
    update: Literal["steps", "episode_end"] = Field(
        "steps", description="when the network is fitted: steps, gradient_steps every train_freq env steps on "
        "minibatches drawn at random; episode_end, once an episode has ended (the vector step in which one or more "
        "ended), train.update_epochs passes over every transition in the replay, shuffled, in minibatches of "
        "replay.batch_size (the last one smaller), as a supervised fit (study 000, whose replay held the last 200 "
        "(S, a, v) triplets); train_freq and gradient_steps are then unused")
    update_epochs: int = Field(10, ge=1, le=10_000, description="episode_end: passes over the replay per fit "
                               "(study 000: Keras' nb_epoch=10)")
    max_episodes: int | None = Field(None, ge=1, description="stop after this many training episodes")
    eval_every: int = Field(5_000, ge=0, description="env steps between greedy evaluations; 0: none")
    eval_episodes: int = Field(10, ge=1, description="episodes per evaluation")
    stop_threshold: float | None = Field(None, description="early stop once the stop metric reaches this")
    stop_metric: Literal["return", "score"] = Field(
        "return", description="what stop_threshold is compared with: the return, or the score (study 002's on "
        "MountainCar-v0: summed |velocity| + 10 for the flag; the return elsewhere)")
    stop_after_evals: int | None = Field(
        None, ge=1, description="stop when stop_threshold holds for this many evaluations in a row"
    )
    stop_after_episodes: int | None = Field(
        None, ge=1, description="stop when stop_threshold holds for this many training episodes in a row"
    )
    stop_mean_episodes: int | None = Field(
        None, ge=1, le=100_000, description="stop when the mean stop metric of the last this many training "
        "episodes reaches stop_threshold (study 002's code: the mean of the last 10 CartPole scores > 495); "
        "judged once that many episodes have ended")
    stop_strict: bool = Field(
        False, description="the stop rules (and solved_at_step) ask for a stop metric above stop_threshold "
        "(>) instead of at least it (>=)")
    checkpoint_every_episodes: int = Field(50, ge=0, description="0: only at the end")
    keep_checkpoints: int = Field(2, ge=1, description="checkpoints kept on disk (newest first)")
    save_replay: bool | None = Field(
        None, description="store the replay buffer in checkpoints; null: for vector observations under 1 GiB"
    )
    record_values: bool = Field(False, description="write values.csv: per step of every training episode, the "
                                "predicted Q of the action taken and the discounted return that followed (000)")
    tensorboard: bool = Field(False, description="also write TensorBoard event files under tb/ (needs the "
                              "tensorboard extra)")
    torch_threads: int = Field(1, ge=1, le=256, description="torch intra-op threads")
    device: Literal["cpu", "cuda", "auto"] = "cpu"

    @model_validator(mode="after")
    def _stop_needs_threshold(self) -> TrainConfig:
        if (self.stop_after_evals or self.stop_after_episodes or self.stop_mean_episodes) \
                and self.stop_threshold is None:
            raise ValueError("stop_after_evals / stop_after_episodes / stop_mean_episodes need "
                             "train.stop_threshold")
        if self.stop_after_evals and self.eval_every == 0:
            raise ValueError("stop_after_evals needs evaluations: train.eval_every must be > 0")
        return self


class RunConfig(_Section):
    """A whole run."""

    name: str = Field("run", description="a label; the default run folder is runs/<name>")
    description: str = Field("", description="one line on what the run is for")
    seed: int = Field(0, ge=0, le=2**31 - 1)
    env: EnvConfig = Field(default_factory=EnvConfig)
    net: NetConfig = Field(default_factory=NetConfig)
    agent: AgentConfig = Field(default_factory=AgentConfig)
    replay: ReplayConfig = Field(default_factory=ReplayConfig)
    explore: ExploreConfig = Field(default_factory=ExploreConfig)
    train: TrainConfig = Field(default_factory=TrainConfig)

    @model_validator(mode="after")
    def _batch_fits_buffer(self) -> RunConfig:
        if self.replay.batch_size > self.replay.capacity:
            raise ValueError(
                f"replay.batch_size ({self.replay.batch_size}) must be <= replay.capacity ({self.replay.capacity})"
            )
        if self.train.update == "episode_end" and self.replay.kind == "prioritized":
            raise ValueError("train.update = 'episode_end' passes over every stored transition in turn, so "
                             "replay.kind = 'prioritized' would sample nothing by priority; allowed with "
                             "episode_end: replay.kind = 'uniform'")
        if self.agent.demo_margin and not self.replay.demonstrations:
            raise ValueError(f"agent.demo_margin = {self.agent.demo_margin} is a loss on demonstrations: set "
                             "replay.demonstrations to at least 1 episode (or agent.demo_margin = 0)")
        if self.agent.demo_margin and self.agent.distributional != "none":
            raise ValueError(f"agent.demo_margin with agent.distributional = {self.agent.distributional!r}: the "
                             "large-margin loss is written for one value per action; allowed with demo_margin: "
                             "agent.distributional = 'none'")
        if self.agent.distributional != "none" and self.net.head == "action-in-input":
            raise ValueError(f"agent.distributional = {self.agent.distributional!r} needs one output per action: "
                             "net.head = 'action-in-input' is not supported; allowed: 'shared', 'per-action', "
                             "'dueling'")
        return self


# ---------------------------------------------------------------- errors in words


def _format_validation_error(err: ValidationError, model: type[BaseModel] = RunConfig) -> str:
    lines = []
    for e in err.errors():
        loc = ".".join(str(p) for p in e["loc"])
        if e["type"] == "extra_forbidden":
            parent = _model_at(model, e["loc"][:-1])
            allowed = ", ".join(parent.model_fields) if parent is not None else "?"
            where = ".".join(str(p) for p in e["loc"][:-1]) or "the top level"
            lines.append(f"unknown key '{loc}'; allowed in {where}: {allowed}")
            continue
        msg = e["msg"].removeprefix("Value error, ")
        if loc:
            shown = repr(e.get("input"))
            shown = shown if len(shown) <= 80 else shown[:77] + "..."
            lines.append(f"{loc} = {shown}: {msg}")
        else:
            lines.append(msg)
    return "invalid config:\n  " + "\n  ".join(lines)


def _model_at(model: type[BaseModel], loc: tuple) -> type[BaseModel] | None:
    for part in loc:
        field = model.model_fields.get(str(part))
        if field is None or not (isinstance(field.annotation, type) and issubclass(field.annotation, BaseModel)):
            return None
        model = field.annotation
    return model


def validate(data: Any) -> RunConfig:
    """Build a RunConfig from a plain mapping, or raise ConfigError in words."""
    if not isinstance(data, dict):
        raise ConfigError(f"a config must be a mapping of sections (env, net, agent, ...), got {type(data).__name__}")
    try:
        return RunConfig.model_validate(data)
    except ValidationError as err:
        raise ConfigError(_format_validation_error(err)) from None


# ---------------------------------------------------------------- presets and files


def preset_names() -> list[str]:
    """The shipped presets, by name."""
    folder = resources.files("dqnlab") / "presets"
    return sorted(p.name[: -len(".yaml")] for p in folder.iterdir() if p.name.endswith(".yaml"))


def read_yaml(text: str, source: str) -> Any:
    """``yaml.safe_load(text)``, its failures as a ConfigError naming ``source`` and, for a syntax error, the line,
    the column and the line itself (with a hint where a tab indents it). Configs, grids, claims files and search
    spaces all read their YAML through this."""
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ConfigError(_yaml_error(err, text, source)) from None
    except RecursionError:
        raise ConfigError(f"{source}: nested too deeply to read") from None


def _read_yaml(text: str, source: str) -> dict[str, Any]:
    data = read_yaml(text, source)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: a config must be a mapping of sections, got {type(data).__name__}")
    return data


def _yaml_error(err: yaml.YAMLError, text: str, source: str) -> str:
    """The file, the line and what is wrong, with a hint for the tab YAML forbids in indentation."""
    mark = getattr(err, "problem_mark", None)
    if mark is None:
        return f"{source}: not valid YAML: {err}"
    lines = text.splitlines()
    line = lines[mark.line] if mark.line < len(lines) else ""
    problem = getattr(err, "problem", None) or str(err)
    context = getattr(err, "context", None)
    hint = ""
    if "\t" in line[: len(line) - len(line.lstrip())] or "'\\t'" in problem:
        hint = "; YAML forbids tabs for indentation: indent with spaces"
    return (f"{source}, line {mark.line + 1}, column {mark.column + 1}: not valid YAML: "
            f"{problem}{f' ({context})' if context else ''}{hint}\n    {line.rstrip()}")


def _preset_data(name: str) -> dict[str, Any]:
    names = preset_names()
    if name not in names:
        raise ConfigError(f"unknown preset '{name}'; presets: {', '.join(names)}")
    text = (resources.files("dqnlab") / "presets" / f"{name}.yaml").read_text()
    return _read_yaml(text, f"preset {name}")


def _deep_merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict) and key != "kwargs":
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _resolve_extends(data: dict[str, Any], depth: int = 0) -> dict[str, Any]:
    """A config may start from a preset: ``extends: cartpole`` then only what differs."""
    if "extends" not in data:
        return data
    if depth > 8:
        raise ConfigError("extends: chain deeper than 8 presets (a loop?)")
    data = dict(data)
    parent = data.pop("extends")
    if not isinstance(parent, str):
        raise ConfigError(f"extends = {parent!r}: must be a preset name; presets: {', '.join(preset_names())}")
    base = _resolve_extends(_preset_data(parent), depth + 1)
    if isinstance(data.get("net"), dict) and "name" in data["net"]:
        base = {k: v for k, v in base.items() if k != "net"}  # naming a network replaces the parent's
    return _deep_merge(base, data)


def is_file_source(source: str | Path) -> bool:
    """Whether ``source`` names a YAML file (by its suffix, or because it is a file) rather than a preset."""
    text = str(source)
    return text.endswith((".yaml", ".yml")) or Path(text).is_file()


def default_run_dir(source: str | Path | RunConfig, config: RunConfig) -> Path:
    """The run folder when none is given: ``runs/<file stem>`` for a YAML file given by path (so that
    ``dqnlab config cartpole > my-run.yaml && dqnlab train my-run.yaml`` trains into runs/my-run, whatever
    ``name`` the file keeps), ``runs/<name>`` for a preset (its name) or a RunConfig."""
    if not isinstance(source, RunConfig) and is_file_source(source):
        return Path("runs") / Path(str(source)).stem
    return Path("runs") / config.name


def load_raw(source: str | Path) -> dict[str, Any]:
    """The mapping of a preset name or a YAML file, `extends` resolved, not yet validated."""
    text = str(source)
    path = Path(text)
    if is_file_source(text):
        if not path.is_file():
            raise ConfigError(f"config file '{text}' does not exist")
        data = _read_yaml(path.read_text(), text)
    else:
        data = _preset_data(text)
        data.setdefault("name", text)
    return _resolve_extends(data)


def parse_override(item: str) -> tuple[list[str], Any]:
    """``section.key=value`` -> (["section", "key"], value); the value is read as YAML, so 1e-3, true, [64, 64]
    and null mean what they say, and pydantic then checks it against the field's type."""
    if "=" not in item:
        raise ConfigError(f"--set {item!r}: expected section.key=value, e.g. agent.lr=0.001")
    key, raw = item.split("=", 1)
    path = [p for p in key.strip().split(".")]
    if not all(path):
        raise ConfigError(f"--set {item!r}: the key '{key}' is not of the form section.key")
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except (yaml.YAMLError, RecursionError):
        value = raw  # then pydantic says it is not of the field's type
    if isinstance(value, str):
        value = _maybe_number(value)
    return path, value


def _maybe_number(text: str) -> Any:
    # PyYAML reads 1e-3 as a string (YAML 1.1); users mean a number.
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def apply_overrides(data: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """Apply ``--set`` items in order. ``--set net.name=study2-b`` replaces the whole net section with that
    named network (fields set beside it, before or after, still apply)."""
    return apply_pairs(data, [(f"--set {item!r}", *parse_override(item)) for item in overrides])


def apply_pairs(data: dict[str, Any], pairs: list[tuple[str, list[str], Any]]) -> dict[str, Any]:
    """Apply (what to call it in an error, key path, value) overrides in order, as ``apply_overrides``."""
    data = copy.deepcopy(data)
    if any(path == ["net", "name"] for _, path, _ in pairs) and isinstance(data.get("net"), dict):
        data["net"] = {}
    for item, path, value in pairs:
        node = data
        for part in path[:-1]:
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ConfigError(f"{item}: '{part}' is a value, not a section")
            node = child
        node[path[-1]] = copy.deepcopy(value)
    return data


def load_config(source: str | Path, overrides: list[str] | None = None, seed: int | None = None) -> RunConfig:
    """A validated RunConfig from a preset name or YAML file, with ``--set`` overrides and an optional seed."""
    data = apply_overrides(load_raw(source), overrides or [])
    if seed is not None:
        data["seed"] = seed
    return validate(data)


def dump_yaml(config: RunConfig) -> str:
    return yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False)


def from_yaml_text(text: str, source: str = "config") -> RunConfig:
    return validate(_resolve_extends(_read_yaml(text, source)))
