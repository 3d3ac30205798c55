"""The batched learner of a population: K members' networks stacked along a leading member axis.

Every member's parameters live in one ``[K, P]`` tensor (``P`` the parameter count of one network), the online and
the target net each, and the optimizer's moments beside them, so that acting, a gradient step, clipping, the
optimizer and the target update are each a handful of batched operations for all members at once. Member ``k``
is exactly a ``DQNAgent``: the same maths (``agent/targets.py``, ``agent/mlp_grad.py``), with its own learning
rate, Adam epsilon, loss, Huber delta, Double DQN or not, Munchausen's target or not (with its alpha, tau and
clip), gradient clipping, weight decay and target update;
``export_member`` / ``import_member`` move a member's whole state to and from a single agent (checkpoints, resume).

Two gradient paths, like the single agent: closed form for plain MLPs (batched matrix products), and autograd for
every other network (``torch.func.functional_call`` under ``torch.vmap`` over the member axis; the members' losses
are summed, so one backward gives each member its own gradient).
"""

from __future__ import annotations

import copy
import warnings
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from dqnlab.agent import mlp_grad, ops
from dqnlab.agent.dqn import DQNAgent
from dqnlab.agent.masking import explore_actions, masked_argmax
from dqnlab.agent.munchausen import munchausen_target
from dqnlab.agent.targets import elementwise_loss, loss_grad, td_target, weighted_loss
from dqnlab.config import ConfigError
from dqnlab.replay import Batch

__all__ = ["PopLearnInfo", "PopulationAgent"]

BETAS = (0.9, 0.999)  # torch.optim.Adam's defaults, which make_optimizer keeps
RMSPROP_ALPHA = 0.99  # torch.optim.RMSprop's default


@dataclass
class PopLearnInfo:
    """What one population step reports; converted to NumPy only when read."""

    loss_tensor: torch.Tensor  # (K,)
    td_error: torch.Tensor  # y - Q(s, a), (K, B)

    @property
    def loss(self) -> np.ndarray:
        return self.loss_tensor.cpu().numpy()

    @property
    def td_abs(self) -> np.ndarray:
        return self.td_error.abs().cpu().numpy()


def _net_signature(net: nn.Module) -> list[tuple[str, str]]:
    """What must agree between members' networks: each module's kind, activation and dropout, each parameter's
    name and shape."""
    sig = []
    for name, module in net.named_modules():
        act = getattr(module, "activation", None)
        desc = type(module).__name__
        names = getattr(module, "activation_names", None)
        if names is not None and len(set(names)) == 1:
            desc += f" activation={names[0]}"
        elif names:
            desc += f" activations={list(names)}"
        elif act is not None:
            desc += f" activation={getattr(act, '__name__', repr(act))}"
        if isinstance(module, nn.Dropout):
            desc += f" p={module.p}"
        sig.append((f"module {name or '(root)'}", desc))
    sig += [(f"parameter {name}", f"shape {list(p.shape)}") for name, p in net.named_parameters()]
    return sig


def _facts(agent: DQNAgent) -> dict:
    """What members must share, from a built agent."""
    return {"net": _net_signature(agent.online), "agent.optimizer": agent.cfg.optimizer,
            "n_actions": agent.n_actions, "device": agent.device}


def _check_compatible(facts0: dict, agent: DQNAgent, k: int) -> None:
    """ConfigError in words where member k cannot share a stack with member 0."""
    facts = _facts(agent)
    sig0, sig = facts0["net"], facts["net"]
    for (what0, desc0), (what, desc) in zip(sig0, sig, strict=False):  # lengths compared below
        if what0 != what or desc0 != desc:
            raise ConfigError(
                f"members of a population must share the network (net.hidden, net.head, net.head_hidden, "
                f"net.activation, net.activations, net.dropout, net.family, the observation shape): member 0 has "
                f"{what0}: {desc0}, member {k} has {what}: {desc}")
    if len(sig) != len(sig0):
        raise ConfigError(f"members of a population must share the network: member 0's has {len(sig0)} "
                          f"modules and parameters, member {k}'s {len(sig)}")
    for field in ("agent.optimizer", "n_actions", "device"):
        if facts0[field] != facts[field]:
            raise ConfigError(f"members of a population must share {field}: member 0 has {facts0[field]!r}, "
                              f"member {k} has {facts[field]!r}")


def _to_tensor(array, device: torch.device) -> torch.Tensor:
    if isinstance(array, torch.Tensor):
        return array.to(device)
    if not array.flags.writeable:
        with warnings.catch_warnings():  # torch warns that it cannot mark the tensor read-only; we only read it
            warnings.simplefilter("ignore", UserWarning)
            return torch.as_tensor(array, device=device)
    return torch.as_tensor(array, device=device)


class PopulationAgent:
    """K DQN agents' online and target networks and optimizers, stacked along a leading member axis."""

    def __init__(self, members: list[DQNAgent]):
        if not members:
            raise ConfigError("a population needs at least one member, got none")
        first = members[0]
        self._facts0 = _facts(first)
        for k, m in enumerate(members[1:], start=1):
            _check_compatible(self._facts0, m, k)
        self.device = first.device
        self.n_actions = first.n_actions
        self.optimizer_kind = first.cfg.optimizer
        # the template whose structure (not weights) every member shares; functional_call runs it on their weights
        self._net = copy.deepcopy(first.online)
        self._net.requires_grad_(False)
        self._has_modes = any(isinstance(m, nn.Dropout) for m in self._net.modules())
        self._closed_form = mlp_grad.supports(self._net) and not self._has_modes
        self._kinds = list(self._net.activation_names) if self._closed_form else None  # each hidden layer's
        self._layout = [(name, tuple(p.shape), p.numel()) for name, p in first.online.named_parameters()]
        self._size = sum(n for _, _, n in self._layout)
        self._slot_keys = ("exp_avg", "exp_avg_sq") if self.optimizer_kind == "adam" else ("square_avg",)
        K, P, dev = len(members), self._size, self.device
        self.online = torch.zeros(K, P, device=dev)
        self.target = torch.zeros(K, P, device=dev)
        self.moments = {key: torch.zeros(K, P, device=dev) for key in self._slot_keys}
        self.opt_steps = np.zeros(K, dtype=np.float64)  # each member's optimizer step count (Adam's bias correction)
        self.updates = np.zeros(K, dtype=np.int64)
        self.cfgs = [m.cfg for m in members]
        self.weight_decays = [0.0] * K
        for k, m in enumerate(members):
            self.import_member(k, m)

    @property
    def K(self) -> int:
        return self.online.shape[0]

    # ------------------------------------------------------------------ layout

    def _views(self, flat: torch.Tensor) -> dict[str, torch.Tensor]:
        """Each parameter as a view [K, *shape] of a [K, P] tensor."""
        views, offset, K = {}, 0, flat.shape[0]
        for name, shape, n in self._layout:
            views[name] = flat[:, offset:offset + n].view(K, *shape)
            offset += n
        return views

    def _layers(self, flat: torch.Tensor) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """A plain MLP's (weight, bias) per layer, stacked; the layout's order is hidden.0, ..., out."""
        v = list(self._views(flat).values())
        return [(v[i], v[i + 1]) for i in range(0, len(v), 2)]

    def _refresh(self) -> None:
        """The per-member settings as [K, 1] tensors and flags, after the members changed."""
        dev, cfgs = self.device, self.cfgs

        def col(values) -> torch.Tensor:
            return torch.tensor(values, dtype=torch.float32, device=dev).unsqueeze(1)

        self._lr = np.array([c.lr for c in cfgs], dtype=np.float64)
        self._eps = col([c.adam_eps for c in cfgs])
        self._wd = col(self.weight_decays) if any(self.weight_decays) else None
        self._neg_lr = col([-c.lr for c in cfgs])
        norms = [np.inf if c.max_grad_norm is None else c.max_grad_norm for c in cfgs]
        self._max_norm = col(norms) if any(c.max_grad_norm is not None for c in cfgs) else None
        self._polyak = np.array([c.target_update == "polyak" for c in cfgs])
        self._hard = np.array([c.target_update == "hard" for c in cfgs])
        self._tau = np.array([c.tau for c in cfgs], dtype=np.float32)
        self._interval = np.array([c.target_update_interval for c in cfgs], dtype=np.int64)
        double = [c.double for c in cfgs]
        self._double = "all" if all(double) else "none" if not any(double) else "some"
        self._double_mask = torch.tensor(double, device=dev).view(-1, 1, 1)
        munchausen = [c.munchausen for c in cfgs]
        self._munchausen = "all" if all(munchausen) else "none" if not any(munchausen) else "some"
        self._munchausen_mask = torch.tensor(munchausen, device=dev).unsqueeze(1)
        self._m_alpha = col([c.munchausen_alpha for c in cfgs])
        self._m_tau = col([c.munchausen_tau for c in cfgs]).unsqueeze(2)
        self._m_clip = col([c.munchausen_clip for c in cfgs])
        kinds = {c.loss for c in cfgs}
        self._loss_kind = kinds.pop() if len(kinds) == 1 else "mixed"
        self._is_mse = torch.tensor([c.loss == "mse" for c in cfgs], device=dev).unsqueeze(1)
        deltas = [c.huber_delta for c in cfgs]
        self._delta: float | torch.Tensor = deltas[0] if len(set(deltas)) == 1 else col(deltas)
        self._fused_groups = None
        if self.optimizer_kind == "adam" and ops.has_fused_adam():
            groups: dict[tuple[float, float, float], list[int]] = {}
            for k, c in enumerate(cfgs):
                groups.setdefault((c.lr, c.adam_eps, self.weight_decays[k]), []).append(k)
            self._fused_groups = [(key, None if len(ks) == len(cfgs) else ks) for key, ks in groups.items()]
            self._rows = {"param": self.online.unbind(0), "exp_avg": self.moments["exp_avg"].unbind(0),
                          "exp_avg_sq": self.moments["exp_avg_sq"].unbind(0)}
            self._step_t = torch.tensor(self.opt_steps, dtype=torch.float32, device=dev)
            self._step_rows = self._step_t.unbind(0)
        self._online_layers = self._layers(self.online) if self._closed_form else None
        self._target_layers = self._layers(self.target) if self._closed_form else None

    # ------------------------------------------------------------------ members in and out

    def import_member(self, k: int, agent: DQNAgent) -> None:
        """Put a single agent's state (weights, target, optimizer, updates, settings) into slot k."""
        _check_compatible(self._facts0, agent, k)
        params = list(agent.online.parameters())
        with torch.no_grad():
            self.online[k] = torch.cat([p.detach().reshape(-1) for p in params]).to(self.device)
            self.target[k] = torch.cat([p.detach().reshape(-1) for p in agent.target.parameters()]).to(self.device)
            step = 0.0
            for key in self._slot_keys:
                parts = []
                for p in params:
                    st = agent.optimizer.state.get(p)
                    if st and key in st:
                        parts.append(st[key].detach().reshape(-1).to(self.device, torch.float32))
                        step = float(st["step"])
                    else:
                        parts.append(torch.zeros(p.numel(), device=self.device))
                self.moments[key][k] = torch.cat(parts)
        self.opt_steps[k] = step
        self.updates[k] = agent.updates
        self.cfgs[k] = agent.cfg
        self.weight_decays[k] = float(agent.optimizer.param_groups[0]["weight_decay"])
        self._refresh()

    def export_member(self, k: int, agent: DQNAgent) -> None:
        """Write member k's weights, target, optimizer state (torch's own format) and update count into
        ``agent``, so that saving it and a later single-run resume work unchanged."""
        _check_compatible(self._facts0, agent, k)
        opt = agent.optimizer
        with torch.no_grad():
            for p, v in zip(agent.online.parameters(), self._views(self.online).values(), strict=True):
                p.copy_(v[k])
            for p, v in zip(agent.target.parameters(), self._views(self.target).values(), strict=True):
                p.copy_(v[k])
            moments = {key: list(self._views(self.moments[key]).values()) for key in self._slot_keys}
            state = {}
            for i in range(len(self._layout)):
                slot = {"step": torch.tensor(float(self.opt_steps[k]), dtype=torch.float32)}
                for key in self._slot_keys:
                    slot[key] = moments[key][i][k].clone()
                state[i] = slot
        # load_state_dict places each value as this optimizer keeps it (the fused Adam's step on the device)
        opt.load_state_dict({"state": state, "param_groups": opt.state_dict()["param_groups"]})
        agent.updates = int(self.updates[k])

    def keep(self, positions: list[int]) -> None:
        """Keep only the members at ``positions`` (in that order), with their state; drop the rest."""
        if not positions:
            raise ValueError("keep: positions is empty; a population keeps at least one member")
        bad = [p for p in positions if not 0 <= p < self.K]
        if bad or len(set(positions)) != len(positions):
            raise ValueError(f"keep: positions {positions} must be distinct members in 0..{self.K - 1}")
        idx = torch.tensor(positions, device=self.device)
        self.online = self.online.index_select(0, idx)
        self.target = self.target.index_select(0, idx)
        self.moments = {key: m.index_select(0, idx) for key, m in self.moments.items()}
        self.opt_steps = self.opt_steps[positions]
        self.updates = self.updates[positions]
        self.cfgs = [self.cfgs[p] for p in positions]
        self.weight_decays = [self.weight_decays[p] for p in positions]
        self._refresh()

    # ------------------------------------------------------------------ acting

    def _forward(self, views: dict[str, torch.Tensor], x: torch.Tensor) -> torch.Tensor:
        """q [K, B, A] of obs [K, B, ...] under the stacked weights ``views`` (the autograd path's forward)."""
        return torch.vmap(lambda p, xk: torch.func.functional_call(self._net, p, (xk,)),
                          randomness="different" if self._has_modes else "error")(views, x)

    def _q(self, flat: torch.Tensor, layers, x: torch.Tensor) -> torch.Tensor:
        if self._closed_form:
            return mlp_grad.forward_keep(layers, self._kinds, x.float().flatten(2))[0]
        return self._forward(self._views(flat), x)

    @torch.no_grad()
    def q_values(self, obs) -> np.ndarray:
        """Q(s, .) [K, B, A] for obs [K, B, *obs_shape], dropout off."""
        return self._q_eval(_to_tensor(obs, self.device)).cpu().numpy()

    def _q_eval(self, obs: torch.Tensor, target: bool = False) -> torch.Tensor:
        """Q of the online (or target) nets with dropout off."""
        flat, layers = (self.target, self._target_layers) if target else (self.online, self._online_layers)
        if not self._has_modes:
            return self._q(flat, layers, obs)
        self._net.eval()
        try:
            return self._q(flat, layers, obs)
        finally:
            self._net.train()

    def act(self, obs: np.ndarray, epsilons: np.ndarray, rngs: list[np.random.Generator],
            with_values: bool = False, mask: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
        """Epsilon-greedy actions [K, N] for obs [K, N, ...]; member k draws from ``rngs[k]`` exactly what
        ``DQNAgent.act`` draws, in the same order. One forward pass for all members. With ``with_values``, also
        the predicted Q of each action taken [K, N]. ``mask`` [K, N, A] bool: the legal actions (random and
        greedy actions among them), where the environment gives masks."""
        K, n = obs.shape[0], obs.shape[1]
        if K != self.K or len(rngs) != K or len(epsilons) != K:
            raise ValueError(f"act: obs has {K} members, epsilons {len(epsilons)}, rngs {len(rngs)}; the "
                             f"population has {self.K}")
        explore = np.empty((K, n), dtype=bool)
        random_actions = np.empty((K, n), dtype=np.int64)
        for k, rng in enumerate(rngs):
            explore[k] = rng.random(n) < epsilons[k]
            random_actions[k] = explore_actions(rng, n, self.n_actions, None if mask is None else mask[k])
        q = self.q_values(obs)
        actions = np.where(explore, random_actions, masked_argmax(q, mask))
        if not with_values:
            return actions, None
        return actions, np.take_along_axis(q, actions[..., None], axis=2)[..., 0]

    # ------------------------------------------------------------------ learning

    def learn(self, batch: Batch) -> PopLearnInfo:
        """One gradient step of every member on its own batch; each member's target update when it is due.
        ``batch``: the replays' Batch with a member axis in front (``obs[K, B, ...]``, ``action[K, B]``, ...;
        NumPy arrays or tensors), as ``SharedReplays.sample`` gathers it; its ``indices`` are not read; its
        ``next_mask`` [K, B, A], where present, restricts the targets' max and argmax to legal actions."""
        t = self.device
        obs, next_obs = _to_tensor(batch.obs, t), _to_tensor(batch.next_obs, t)
        action = _to_tensor(batch.action, t).long()
        reward = _to_tensor(batch.reward, t).float()
        discount = _to_tensor(batch.discount, t).float()
        terminated = _to_tensor(batch.terminated, t).bool()
        weights = _to_tensor(batch.weights, t).float()
        next_mask = None if batch.next_mask is None else _to_tensor(batch.next_mask, t).bool()
        if obs.shape[0] != self.K:
            raise ValueError(f"learn: the batch has {obs.shape[0]} members, the population {self.K}")
        if self._closed_form:
            loss, td_error, grad = self._closed_form_step(obs, action, reward, discount, terminated, next_obs,
                                                          weights, next_mask)
        else:
            loss, td_error, grad = self._autograd_step(obs, action, reward, discount, terminated, next_obs,
                                                       weights, next_mask)
        with torch.no_grad():
            self._optimizer_step(grad)
            self.updates += 1
            self._update_target()
        return PopLearnInfo(loss_tensor=loss.detach(), td_error=td_error)

    def _picker(self, next_q_online: torch.Tensor | None, next_q_target: torch.Tensor) -> torch.Tensor | None:
        """What picks a*: the online net's values for Double DQN members, the target's for the others."""
        if self._double == "some":
            return torch.where(self._double_mask, next_q_online, next_q_target)
        return next_q_online

    def _target(self, reward, discount, terminated, action, q_target, next_q_target, next_q_online, next_mask=None):
        """Each member's target y [K, B]: the Bellman target (among the legal next actions where ``next_mask`` is
        given), or Munchausen's for its members (``q_target``, the target nets' Q of obs, is None when no member
        needs it)."""
        if self._munchausen == "none":
            return td_target(reward, discount, terminated, next_q_target, self._picker(next_q_online, next_q_target),
                             next_mask)
        if next_mask is not None:
            raise ConfigError("agent.munchausen = true with an environment that gives action masks: Munchausen's "
                              "soft target over legal actions only is not implemented; set env.action_mask = 'off' "
                              "or agent.munchausen = false")
        y_m = munchausen_target(reward, discount, terminated, action, q_target, next_q_target, self._m_alpha,
                                self._m_tau, self._m_clip)
        if self._munchausen == "all":
            return y_m
        y = td_target(reward, discount, terminated, next_q_target, self._picker(next_q_online, next_q_target))
        return torch.where(self._munchausen_mask, y_m, y)

    def _per_sample_loss(self, q: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        if self._loss_kind != "mixed":
            return elementwise_loss(q, y, self._loss_kind, self._delta)
        return torch.where(self._is_mse, elementwise_loss(q, y, "mse"), elementwise_loss(q, y, "huber", self._delta))

    def _loss_grad(self, q: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        if self._loss_kind != "mixed":
            return loss_grad(q, y, self._loss_kind, self._delta)
        return torch.where(self._is_mse, loss_grad(q, y, "mse"), loss_grad(q, y, "huber", self._delta))

    @torch.no_grad()
    def _closed_form_step(self, obs, action, reward, discount, terminated, next_obs, weights, next_mask=None):
        """mlp_grad.mlp_dqn_step on stacked weights: (loss [K], td [K, B], gradient [K, P])."""
        K, n = action.shape
        x, nx = obs.float().flatten(2), next_obs.float().flatten(2)
        act, layers = self._kinds, self._online_layers
        if self._double != "none":
            q_all, inputs = mlp_grad.forward_keep(layers, act, torch.cat([x, nx], dim=1))
            q, next_q_online = q_all[:, :n], q_all[:, n:]
        else:
            q, inputs = mlp_grad.forward_keep(layers, act, x)
            next_q_online = None
        q_target = None
        if self._munchausen != "none":  # the target nets on obs and next_obs in one pass
            q_t = mlp_grad.forward_keep(self._target_layers, act, torch.cat([x, nx], dim=1))[0]
            q_target, next_q_target = q_t[:, :n], q_t[:, n:]
        else:
            next_q_target = mlp_grad.forward_keep(self._target_layers, act, nx)[0]
        y = self._target(reward, discount, terminated, action, q_target, next_q_target, next_q_online, next_mask)
        idx = action.unsqueeze(-1)
        q_taken = q.gather(-1, idx).squeeze(-1)
        per = self._per_sample_loss(q_taken, y)
        dlast = self._loss_grad(q_taken, y)
        dq = torch.zeros_like(q).scatter_(-1, idx, (dlast * weights).unsqueeze(-1).div_(n))
        grads = mlp_grad.mlp_grads(layers, act, inputs, n, dq)
        grad = torch.cat([g.reshape(K, -1) for pair in grads for g in pair], dim=1)
        return weighted_loss(per, weights), y - q_taken, grad

    def _autograd_step(self, obs, action, reward, discount, terminated, next_obs, weights, next_mask=None):
        """The loss by autograd through vmap over the members: (loss [K], td [K, B], gradient [K, P])."""
        n = action.shape[1]
        flat = self.online.detach().requires_grad_(True)
        views = self._views(flat)
        with torch.no_grad():
            q_target = None
            if self._munchausen != "none":
                q_t = self._q_eval(torch.cat([obs, next_obs], dim=1), target=True)
                q_target, next_q_target = q_t[:, :n], q_t[:, n:]
            else:
                next_q_target = self._q_eval(next_obs, target=True)
        if self._double != "none" and not self._has_modes:
            q_all = self._forward(views, torch.cat([obs, next_obs], dim=1))
            q_obs, next_q_online = q_all[:, :n], q_all[:, n:].detach()
        else:
            q_obs, next_q_online = self._forward(views, obs), None
            if self._double != "none":  # dropout: targets come from the network in eval mode
                with torch.no_grad():
                    next_q_online = self._q_eval(next_obs)
        with torch.no_grad():
            y = self._target(reward, discount, terminated, action, q_target, next_q_target, next_q_online, next_mask)
        q = q_obs.gather(-1, action.unsqueeze(-1)).squeeze(-1)
        loss = weighted_loss(self._per_sample_loss(q, y), weights)
        (grad,) = torch.autograd.grad(loss.sum(), flat)
        return loss, y - q.detach(), grad

    def _optimizer_step(self, grad: torch.Tensor) -> None:
        """(Under no_grad.) Clip each member's gradient to its own global norm, then Adam or RMSprop with each
        member's lr, eps and L2 weight decay: torch's fused Adam kernel where this torch has it, else torch.optim's
        non-fused formulas on the stacked tensors (RMSprop always)."""
        if self._max_norm is not None:
            norm = torch.linalg.vector_norm(grad, dim=1, keepdim=True)
            grad = grad / norm.add_(1e-6).div_(self._max_norm).clamp_min_(1.0)
        param = self.online
        self.opt_steps += 1
        if self._fused_groups is not None:
            self._fused_adam(grad)
            return
        if self._wd is not None:
            grad = grad.add(param * self._wd)
        if self.optimizer_kind == "rmsprop":
            square_avg = self.moments["square_avg"]
            square_avg.mul_(RMSPROP_ALPHA).addcmul_(grad, grad, value=1 - RMSPROP_ALPHA)
            param.addcdiv_(grad * self._neg_lr, square_avg.sqrt().add_(self._eps))
            return
        beta1, beta2 = BETAS
        exp_avg, exp_avg_sq = self.moments["exp_avg"], self.moments["exp_avg_sq"]
        exp_avg.lerp_(grad, 1 - beta1)
        exp_avg_sq.mul_(beta2).addcmul_(grad, grad, value=1 - beta2)
        # the bias corrections in float64 from the step counts, as torch.optim.Adam computes them
        step = self.opt_steps[0]
        if (self.opt_steps == step).all():  # the usual case: Python scalars, nothing to move to the device
            denom = exp_avg_sq.sqrt().div_(np.sqrt(1 - beta2 ** step)).add_(self._eps)
            param.addcdiv_(exp_avg * self._neg_lr, denom, value=1 / (1 - beta1 ** step))
            return
        per_member = np.stack([-self._lr / (1 - beta1 ** self.opt_steps), np.sqrt(1 - beta2 ** self.opt_steps)])
        neg_step_size, bc2_sqrt = torch.from_numpy(per_member.astype(np.float32)).to(self.device).unsqueeze(2)
        denom = (exp_avg_sq.sqrt() / bc2_sqrt).add_(self._eps)
        param.addcdiv_(exp_avg * neg_step_size, denom)

    def _fused_adam(self, grad: torch.Tensor) -> None:
        """Adam by torch's fused kernel (the single agent's optimizer where this torch has it): one call per set of
        members sharing lr, eps and weight decay, on their rows of the stacked tensors; each row's own step
        count gives its bias correction."""
        self._step_t.add_(1)
        grads = grad.unbind(0)
        beta1, beta2 = BETAS
        lists = (self._rows["param"], grads, self._rows["exp_avg"], self._rows["exp_avg_sq"], self._step_rows)
        for (lr, eps, wd), members in self._fused_groups:
            params, grad_rows, exp_avgs, exp_avg_sqs, steps = (
                lists if members is None else [[rows[k] for k in members] for rows in lists])
            ops.PRIVATE["_fused_adam_"](
                params, grad_rows, exp_avgs, exp_avg_sqs, [], steps, amsgrad=False, lr=lr, beta1=beta1,
                beta2=beta2, weight_decay=wd, eps=eps, maximize=False, grad_scale=None, found_inf=None)

    def _update_target(self) -> None:
        """(Under no_grad.) Per member: a hard copy when its interval divides its update count, a Polyak step with
        its tau, or nothing (target_update 'episode': ``episodes_ended`` copies); one lerp for all (weight 1
        copies exactly, weight 0 leaves the target as it is)."""
        due = self._hard & (self.updates % self._interval == 0)
        if not due.any() and not self._polyak.any():
            return
        w = np.where(self._polyak, self._tau, due.astype(np.float32)).astype(np.float32)
        self.target.lerp_(self.online, torch.from_numpy(w).to(self.device).unsqueeze(1))

    @torch.no_grad()
    def episodes_ended(self, counts) -> None:
        """``counts[k]``: the training episodes member k ended in the last step (its gradient steps taken);
        members with agent.target_update = 'episode' and an episode ended get a copy of their online weights, as
        ``DQNAgent.episodes_ended``."""
        rows = [k for k, (n, c) in enumerate(zip(counts, self.cfgs, strict=True))
                if n and c.target_update == "episode"]
        if rows:
            idx = torch.tensor(rows, device=self.device)
            self.target.index_copy_(0, idx, self.online.index_select(0, idx))
