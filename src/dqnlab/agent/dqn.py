"""The DQN learner: acting epsilon-greedily, a gradient step on a batch, and the target network.

The maths are plain functions (``agent/targets.py``: the target, the loss) tested against hand-computed numbers;
the ``DQNAgent`` class only holds the networks and the optimizer and wires the functions together.
"""

from __future__ import annotations

import warnings

import numpy as np
import torch
from torch import nn

from dqnlab.agent import adam, distributional, mlp_grad, ops
from dqnlab.agent.adam import FusedAdam
from dqnlab.agent.masking import explore_actions, masked_argmax
from dqnlab.agent.munchausen import munchausen_target
from dqnlab.agent.targets import elementwise_loss, large_margin, td_target, weighted_loss
from dqnlab.config import AgentConfig, ConfigError, NetConfig
from dqnlab.nets import build_qnet
from dqnlab.nets.noisy import noisy_layers, with_noise
from dqnlab.replay import Batch


def clip_divisor(grads: list[torch.Tensor], max_norm: float) -> torch.Tensor:
    """max(1, (global L2 norm + 1e-6) / max_norm): dividing the gradients by it clips their norm to max_norm."""
    total = torch.linalg.vector_norm(torch.stack(ops.norms(grads)))
    return total.add_(1e-6).div_(max_norm).clamp_min_(1.0)


@torch.no_grad()
def clip_grad_norm(params: list[torch.Tensor], max_norm: float) -> None:
    """Scale the gradients so their global L2 norm is at most ``max_norm`` (torch's clip_grad_norm_, without its
    per-call bookkeeping, which costs more than the maths for small networks)."""
    grads = [p.grad for p in params if p.grad is not None]
    if grads:
        ops.div_(grads, clip_divisor(grads, max_norm))


def make_optimizer(cfg: AgentConfig, params: list[torch.Tensor], weight_decay: float = 0.0
                   ) -> torch.optim.Optimizer | FusedAdam:
    """Adam or RMSprop, with L2 weight decay (net.weight_decay). Adam is the fused kernel where this torch build
    has it for the parameters' device: FusedAdam (agent/adam.py: torch.optim.Adam(fused=True)'s numbers and
    state_dict, without importing torch's compiler stack), else torch.optim.Adam."""
    if cfg.optimizer == "adam" and adam.applies(params):
        return FusedAdam(params, lr=cfg.lr, eps=cfg.adam_eps, weight_decay=weight_decay)
    if cfg.optimizer == "rmsprop":
        return torch.optim.RMSprop(params, lr=cfg.lr, eps=cfg.adam_eps, weight_decay=weight_decay)
    if not ops.has_fused_adam():
        return torch.optim.Adam(params, lr=cfg.lr, eps=cfg.adam_eps, weight_decay=weight_decay)
    try:
        return torch.optim.Adam(params, lr=cfg.lr, eps=cfg.adam_eps, weight_decay=weight_decay, fused=True)
    except (RuntimeError, TypeError):
        return torch.optim.Adam(params, lr=cfg.lr, eps=cfg.adam_eps, weight_decay=weight_decay)


def _fused_adam_lists(opt: torch.optim.Optimizer | FusedAdam) -> tuple | None:
    """(state, params, exp_avgs, exp_avg_sqs, steps, group) of a single-group fused Adam, or None where the plain
    ``step()`` must run (another optimizer, amsgrad, several groups, no torch._fused_adam_)."""
    if not isinstance(opt, (FusedAdam, torch.optim.Adam)) or len(opt.param_groups) != 1 or not ops.has_fused_adam():
        return None
    group = opt.param_groups[0]
    if not group.get("fused") or group.get("amsgrad") or group.get("maximize") or group.get("capturable"):
        return None
    params = [p for p in group["params"]]
    states = [opt.state.get(p) for p in params]
    if any(not st or "exp_avg" not in st for st in states) or isinstance(group["lr"], torch.Tensor):
        return None
    return (opt.state, params, [st["exp_avg"] for st in states], [st["exp_avg_sq"] for st in states],
            [st["step"] for st in states], group)


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ConfigError("train.device = 'cuda': no CUDA device is available here; allowed: 'cpu', 'auto'")
    return torch.device(name)


class LearnInfo:
    """What one gradient step reports, computed only when read: the loss from Q(s, a), the target y and the
    weights (a run reads it once per burst of gradient steps), the TD errors y - Q(s, a) (read by prioritized
    replay); the same numbers as computing them at once. ``loss`` / ``td_error`` given are kept as they are."""

    __slots__ = ("_q_taken", "_y", "_weights", "_kind", "_huber_delta", "_loss", "_td_error")

    def __init__(self, q_taken: torch.Tensor | None, y: torch.Tensor | None, weights: torch.Tensor | None, kind: str,
                 huber_delta: float, loss: torch.Tensor | None = None, td_error: torch.Tensor | None = None):
        self._q_taken, self._y, self._weights = q_taken, y, weights
        self._kind, self._huber_delta = kind, huber_delta
        self._loss, self._td_error = loss, td_error

    @classmethod
    def known(cls, loss: torch.Tensor, td_error: torch.Tensor) -> LearnInfo:
        """A step's report whose loss and TD errors are already computed (the autograd path)."""
        return cls(None, None, None, "", 0.0, loss=loss, td_error=td_error)

    @property
    def loss_tensor(self) -> torch.Tensor:
        if self._loss is None:
            with torch.no_grad():
                self._loss = weighted_loss(elementwise_loss(self._q_taken, self._y, self._kind, self._huber_delta),
                                           self._weights)
        return self._loss

    @property
    def td_error(self) -> torch.Tensor:
        """y - Q(s, a) per sample, (B,)."""
        if self._td_error is None:
            self._td_error = self._y - self._q_taken
        return self._td_error

    @property
    def loss(self) -> float:
        return float(self.loss_tensor)

    @property
    def td_abs(self) -> np.ndarray:
        """|y - Q(s, a)| per sample, for prioritized replay."""
        return self.td_error.abs().cpu().numpy()


class DQNAgent:
    """Online and target Q-networks with their optimizer."""

    def __init__(
        self,
        agent_cfg: AgentConfig,
        net_cfg: NetConfig,
        obs_shape: tuple[int, ...],
        n_actions: int,
        device: torch.device | str = "cpu",
    ):
        self.cfg = agent_cfg
        self.n_actions = int(n_actions)
        self.device = torch.device(device)
        self.online = build_qnet(net_cfg, obs_shape, n_actions, agent_cfg).to(self.device)
        self.target = build_qnet(net_cfg, obs_shape, n_actions, agent_cfg).to(self.device)
        self.target.load_state_dict(self.online.state_dict())
        self.target.requires_grad_(False)
        self.target.eval()
        self._params = list(self.online.parameters())
        # the parameters in matching order, for the target updates (no network holds learned buffers)
        self._online_tensors = self._params
        self._target_tensors = list(self.target.parameters())
        self.optimizer = make_optimizer(agent_cfg, self._params, net_cfg.weight_decay)
        # Dropout must be off while acting and computing targets; networks without it skip the switching.
        self._has_modes = any(isinstance(m, nn.Dropout) for m in self.online.modules())
        # Plain MLPs get their gradients in closed form (agent/mlp_grad.py): the same numbers, a third of the time.
        self._closed_form = (mlp_grad.supports(self.online) and not self._has_modes
                             and not agent_cfg.demo_margin)  # DQfD's margin term takes autograd
        self._adam_fast: tuple | None = None
        self.updates = 0  # gradient steps taken
        # Noisy networks draw their noise from a generator of their own (its state goes into checkpoints), seeded
        # from torch's global generator, so a run's seed fixes it; networks without noisy layers draw nothing.
        self.noise_generator: torch.Generator | None = None
        if noisy_layers(self.online):
            self.noise_generator = torch.Generator(device=self.device)
            self.noise_generator.manual_seed(int(torch.randint(0, 2**62, (1,))))
        self._readonly: dict[int, tuple[np.ndarray, torch.Tensor]] = {}
        # IQN's fractions come from a generator of the agent's own, seeded from torch's (so by the run's seed)
        # and kept in checkpoints; no other variant draws from it
        self.tau_generator: torch.Generator | None = None
        if agent_cfg.distributional == "iqn":
            self.tau_generator = torch.Generator(device=self.device)
            self.tau_generator.manual_seed(int(torch.randint(0, 2**62, (1,))))

    def generator_tensors(self) -> dict[str, torch.Tensor]:
        """The agent's own generators' states (noisy layers' noise, IQN's fractions), for the checkpoint's
        state.safetensors."""
        out = {}
        if self.noise_generator is not None:
            out["rng.noise"] = self.noise_generator.get_state()
        if self.tau_generator is not None:
            out["rng.taus"] = self.tau_generator.get_state()
        return out

    def load_generator_tensors(self, tensors: dict[str, torch.Tensor]) -> None:
        if self.noise_generator is not None:
            self.noise_generator.set_state(tensors["rng.noise"])
        if self.tau_generator is not None:
            self.tau_generator.set_state(tensors["rng.taus"])

    # ------------------------------------------------------------------ acting

    def _tensor(self, array: np.ndarray) -> torch.Tensor:
        if not array.flags.writeable:
            return self._readonly_tensor(array)
        return torch.as_tensor(array, device=self.device)

    def _readonly_tensor(self, array: np.ndarray) -> torch.Tensor:
        """A read-only array (uniform replay's shared discount and weight columns) as a tensor, converted once
        and kept while the same array comes back (a few at most); the learner only reads it."""
        hit = self._readonly.get(id(array))
        if hit is not None and hit[0] is array:
            return hit[1]
        with warnings.catch_warnings():  # torch warns that it cannot mark the tensor read-only
            warnings.simplefilter("ignore", UserWarning)
            tensor = torch.as_tensor(array, device=self.device)
        if len(self._readonly) >= 8:
            self._readonly.clear()
        self._readonly[id(array)] = (array, tensor)
        return tensor

    @torch.inference_mode()
    def q_values(self, obs: np.ndarray) -> np.ndarray:
        """Q(s, .) for a batch of observations, (B, A)."""
        if not self._has_modes:
            return self.online(self._tensor(obs)).cpu().numpy()
        self.online.eval()
        try:
            return self.online(self._tensor(obs)).cpu().numpy()
        finally:
            self.online.train()

    def greedy(self, obs: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """The greedy actions of the mean network (noise off): what evaluations play; among the legal actions
        where ``mask`` (B, A) bool is given."""
        return masked_argmax(self.q_values(obs), mask)

    def _forward(self, net: nn.Module, x: torch.Tensor, rows: int = 1) -> torch.Tensor:
        """``net(x)``; for a noisy network with fresh noise (``rows`` 1: one draw for the batch; the batch size:
        one per sample), cleared after, so the mean network is what every other caller sees."""
        return with_noise(net, self.noise_generator, lambda: net(x), rows=rows)

    @torch.inference_mode()
    def _acting_greedy(self, obs: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """The actions the behaviour policy picks, among the legal ones where ``mask`` is given: greedy; for a
        noisy network with fresh noise per copy (each copy of a vector env acts with its own sample of the
        network, as independent actors would); for IQN by the mean over agent.iqn_act_taus sampled fractions
        (Dabney et al. 2018b; q_values takes fixed midpoints, so evaluations are deterministic)."""
        if self.noise_generator is None and self.tau_generator is None:
            return self.greedy(obs, mask)
        x = self._tensor(obs)
        if self._has_modes:
            self.online.eval()
        try:
            if self.tau_generator is None:
                q = self._forward(self.online, x, rows=len(obs))
            else:
                taus = distributional.sample_taus(self.tau_generator, len(x), self.cfg.iqn_act_taus, self.device)
                # one noise draw for the batch: IQN's rows are (copy, fraction) pairs
                q = with_noise(self.online, self.noise_generator, lambda: self.online.dist(x, taus)).mean(dim=-1)
            return masked_argmax(q.cpu().numpy(), mask)
        finally:
            if self._has_modes:
                self.online.train()

    def act(self, obs: np.ndarray, epsilon: float, rng: np.random.Generator, mask: np.ndarray | None = None
            ) -> np.ndarray:
        """Epsilon-greedy actions for a batch of observations; the network runs only when some copy exploits.
        With ``mask`` (B, A) bool, both the random and the greedy actions are legal ones."""
        n = len(obs)
        explore = rng.random(n) < epsilon
        random_actions = explore_actions(rng, n, self.n_actions, mask)
        if explore.all():
            return random_actions
        return np.where(explore, random_actions, self._acting_greedy(obs, mask))

    def act_with_values(self, obs: np.ndarray, epsilon: float, rng: np.random.Generator,
                        mask: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Epsilon-greedy actions and the predicted Q of each action taken (the network always runs; a noisy
        network picks with its noise, and the Q reported is the mean network's)."""
        n = len(obs)
        explore = rng.random(n) < epsilon
        random_actions = explore_actions(rng, n, self.n_actions, mask)
        q = self.q_values(obs)
        acting = self.noise_generator is not None or self.tau_generator is not None
        picked = self._acting_greedy(obs, mask) if acting else masked_argmax(q, mask)
        actions = np.where(explore, random_actions, picked)
        return actions, q[np.arange(n), actions]

    # ------------------------------------------------------------------ learning

    def learn(self, batch: Batch) -> LearnInfo:
        """One gradient step on a batch; updates the target network when it is due."""
        t = self._tensor
        obs, next_obs = t(batch.obs), t(batch.next_obs)
        action = t(batch.action).long()
        reward = t(batch.reward).float()
        discount = t(batch.discount).float()
        terminated = t(batch.terminated).bool()
        weights = t(batch.weights).float()
        next_mask = None if batch.next_mask is None else t(batch.next_mask).bool()
        demo = None if batch.demo is None or not self.cfg.demo_margin else t(batch.demo).bool()
        if next_mask is not None and self.cfg.munchausen:
            raise ConfigError("agent.munchausen = true with an environment that gives action masks: Munchausen's "
                              "soft target over legal actions only is not implemented; set env.action_mask = 'off' "
                              "or agent.munchausen = false")

        kind, delta = self.cfg.loss, self.cfg.huber_delta
        if self._closed_form:  # the loss and TD errors are left to LearnInfo, computed only if read
            y = None
            if self.cfg.munchausen:
                with torch.no_grad():
                    y = self._munchausen_y(obs, action, reward, discount, terminated, next_obs)
            q_taken, y = mlp_grad.mlp_dqn_grads(self.online, self.target, obs, action, reward, discount,
                                                terminated, next_obs, weights, self.cfg.double, kind, delta,
                                                next_mask, y=y)
            info = LearnInfo(q_taken, y, weights, kind, delta)
        elif self.cfg.distributional != "none":  # td_error: the per-sample distributional loss (priorities)
            loss, per_sample = distributional.distributional_loss(self, obs, action, reward, discount, terminated,
                                                                  next_obs, weights, next_mask)
            info = LearnInfo.known(loss.detach(), per_sample)
        else:
            loss, td_error = self._autograd_loss(obs, action, reward, discount, terminated, next_obs, weights,
                                                 next_mask, demo)
            info = LearnInfo.known(loss.detach(), td_error)
        with torch.no_grad():  # one context for both: entering one costs as much as a small op
            self._optimizer_step()
            self.updates += 1
            self._update_target()
        return info

    def _munchausen_y(self, obs, action, reward, discount, terminated, next_obs) -> torch.Tensor:
        """(Under no_grad.) Munchausen's target from one target pass over obs and next_obs together (one noise
        draw for both, for a noisy network: one sample of the target network rates s and s')."""
        q_both = self._forward(self.target, torch.cat([obs, next_obs]))
        c = self.cfg
        return munchausen_target(reward, discount, terminated, action, q_both[: len(obs)], q_both[len(obs):],
                                 c.munchausen_alpha, c.munchausen_tau, c.munchausen_clip)

    def _autograd_loss(self, obs, action, reward, discount, terminated, next_obs, weights, next_mask=None,
                       demo=None):
        """The loss by autograd, for any network; leaves the gradients in ``.grad``. A noisy network draws
        independent noise for each pass (Fortunato et al. 2018's epsilon', epsilon and epsilon''): first the
        target net's on next_obs (with Munchausen, on obs and next_obs), then, layer by layer, the online net's on
        obs and, for Double DQN, on next_obs (one online pass over both, each half with its own noise).
        ``next_mask``: the next states' legal actions, or None. ``demo`` (B,) bool: which transitions are
        demonstrations, for DQfD's large-margin term (``agent.demo_margin`` times its mean over the batch, 0 for
        the agent's own transitions); the TD errors returned (priorities) are the TD part's alone."""
        with torch.no_grad():
            if self.cfg.munchausen:
                y = self._munchausen_y(obs, action, reward, discount, terminated, next_obs)
            else:
                next_q_target = self._forward(self.target, next_obs)
        if self.cfg.double and not self._has_modes:
            # One online pass over obs and next_obs together: half the dispatch cost of two.
            both = torch.cat([obs, next_obs])
            q_all = with_noise(self.online, self.noise_generator, lambda: self.online(both),
                               block=[len(obs), len(next_obs)])
            q_obs, next_q_online = q_all[: len(obs)], q_all[len(obs):].detach()
        else:
            q_obs, next_q_online = self._forward(self.online, obs), None
            if self.cfg.double:  # dropout: targets come from the network in eval mode
                with torch.no_grad():
                    self.online.eval()
                    next_q_online = self._forward(self.online, next_obs)
                    self.online.train()
        if not self.cfg.munchausen:
            with torch.no_grad():
                y = td_target(reward, discount, terminated, next_q_target, next_q_online, next_mask)
        q = q_obs.gather(1, action.unsqueeze(1)).squeeze(1)
        loss = weighted_loss(elementwise_loss(q, y, self.cfg.loss, self.cfg.huber_delta), weights)
        if demo is not None:
            loss = loss + self.cfg.demo_margin * (large_margin(q_obs, action, self.cfg.demo_margin_l)
                                                  * demo).mean()
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        return loss, y - q.detach()

    def _optimizer_step(self) -> None:
        """(Under no_grad.) Clip the gradient norm to ``max_grad_norm`` and take an optimizer step.

        For the fused Adam, its kernel is called straight on cached lists, skipping torch.optim's per-step
        regrouping (a third of a small network's step), and the clipping factor goes in as the kernel's
        ``grad_scale`` (it divides the gradients by it), so clipping costs no pass of its own. Same state, same
        numbers as clip_grad_norm_ + Adam.step (tests/test_mlp_grad.py)."""
        opt, max_norm = self.optimizer, self.cfg.max_grad_norm
        fast = self._adam_fast
        if fast is None or fast[0] is not opt.state:
            if max_norm is not None:
                clip_grad_norm(self._params, max_norm)
            opt.step()
            self._adam_fast = _fused_adam_lists(opt)
            return
        _, params, exp_avgs, exp_avg_sqs, steps, group = fast
        grads = [p.grad for p in params]
        scale = None if max_norm is None else clip_divisor(grads, max_norm)
        ops.fused_adam_(params, grads, exp_avgs, exp_avg_sqs, steps, group, scale)

    def _update_target(self) -> None:
        """(Under no_grad.) Hard copy when due, or a Polyak step (agent.target_update = 'episode': none here)."""
        kind = self.cfg.target_update
        if kind == "polyak":
            ops.lerp_(self._target_tensors, self._online_tensors, self.cfg.tau)
        elif kind == "hard" and self.updates % self.cfg.target_update_interval == 0:
            ops.copy_(self._target_tensors, self._online_tensors)

    def episodes_ended(self, count: int) -> None:
        """``count`` training episodes ended in the last step (its gradient steps taken): with
        agent.target_update = 'episode' the target network becomes a copy of the online one."""
        if count and self.cfg.target_update == "episode":
            with torch.no_grad():
                ops.copy_(self._target_tensors, self._online_tensors)
