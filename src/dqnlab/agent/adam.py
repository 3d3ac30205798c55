"""Adam on torch's fused kernel, without torch.optim: the same numbers and the same state_dict as
``torch.optim.Adam(fused=True)``, at a fraction of the start-up cost.

Every ``torch.optim.Optimizer`` method (construction, ``step``, ``zero_grad``, ``state_dict``, ``load_state_dict``)
imports torch's compiler stack (``torch._dynamo``, and with it sympy and torch.fx) the first time it runs: about a
second of a CartPole run's few. ``FusedAdam`` keeps the state exactly as torch's fused Adam does (per parameter
``step`` as a float32 scalar on the parameter's device, ``exp_avg``, ``exp_avg_sq``; one group with torch's keys in
torch's order), so its ``state_dict`` is the one torch writes and reads (checkpoints are the same files either
way), and its ``step`` calls the same kernel with the same arguments. ``tests/test_adam.py`` compares the two.
"""

from __future__ import annotations

from collections import defaultdict
from copy import deepcopy
from typing import Any

import torch

from dqnlab.agent import ops

# The devices with a fused Adam kernel in the tested torch range; elsewhere the agent uses torch.optim.Adam.
FUSED_DEVICES = ("cpu", "cuda")


def applies(params: list[torch.Tensor]) -> bool:
    """Whether FusedAdam can hold these parameters: torch has the kernel, and they are floating point on a
    device it covers."""
    return ops.has_fused_adam() and bool(params) and all(
        p.is_floating_point() and p.device.type in FUSED_DEVICES for p in params)


class FusedAdam:
    """The part of ``torch.optim.Adam(params, lr, eps=eps, weight_decay=wd, fused=True)`` that dqnlab uses:
    ``param_groups``, ``state``, ``step``, ``zero_grad``, ``state_dict``, ``load_state_dict``."""

    def __init__(self, params: list[torch.Tensor], lr: float, eps: float = 1e-8, weight_decay: float = 0.0,
                 betas: tuple[float, float] = (0.9, 0.999)):
        if not lr >= 0.0:
            raise ValueError(f"Invalid learning rate: {lr}")
        if not eps >= 0.0:
            raise ValueError(f"Invalid epsilon value: {eps}")
        if not weight_decay >= 0.0:
            raise ValueError(f"Invalid weight_decay value: {weight_decay}")
        params = list(params)
        if not params:
            raise ValueError("optimizer got an empty parameter list")
        # torch.optim.Adam's defaults, in its order (state_dict writes the group as it is)
        self.param_groups: list[dict[str, Any]] = [{
            "params": params, "lr": lr, "betas": (float(betas[0]), float(betas[1])), "eps": eps,
            "weight_decay": weight_decay, "amsgrad": False, "maximize": False, "foreach": None,
            "capturable": False, "differentiable": False, "fused": True, "decoupled_weight_decay": False,
        }]
        self.state: defaultdict[torch.Tensor, dict[str, Any]] = defaultdict(dict)

    def zero_grad(self, set_to_none: bool = True) -> None:
        for p in self.param_groups[0]["params"]:
            if p.grad is None:
                continue
            if set_to_none:
                p.grad = None
                continue
            if p.grad.grad_fn is not None:
                p.grad.detach_()
            else:
                p.grad.requires_grad_(False)
            p.grad.zero_()

    @torch.no_grad()
    def step(self) -> None:
        """One Adam step of the parameters that have a gradient; their state starts at zero on the first."""
        group = self.param_groups[0]
        params, grads, exp_avgs, exp_avg_sqs, steps = [], [], [], [], []
        for p in group["params"]:
            if p.grad is None:
                continue
            if p.grad.is_sparse:
                raise RuntimeError("Adam does not support sparse gradients")
            state = self.state[p]
            if not state:
                state["step"] = torch.zeros((), dtype=torch.float32, device=p.device)
                state["exp_avg"] = torch.zeros_like(p, memory_format=torch.preserve_format)
                state["exp_avg_sq"] = torch.zeros_like(p, memory_format=torch.preserve_format)
            params.append(p)
            grads.append(p.grad)
            exp_avgs.append(state["exp_avg"])
            exp_avg_sqs.append(state["exp_avg_sq"])
            steps.append(state["step"])
        if params:
            ops.fused_adam_(params, grads, exp_avgs, exp_avg_sqs, steps, group, None)

    def state_dict(self) -> dict[str, Any]:
        """torch.optim's layout: state by parameter index, the group with its parameters as indices."""
        group = self.param_groups[0]
        index = {id(p): i for i, p in enumerate(group["params"])}
        packed = {k: v for k, v in group.items() if k != "params"}
        packed["params"] = list(range(len(group["params"])))
        return {"state": {index[id(p)]: v for p, v in self.state.items()}, "param_groups": [packed]}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        """Load a state_dict of this class or of torch.optim.Adam, as torch's load_state_dict does: the saved
        group's hyperparameters replace the current ones, tensors go to each parameter's device (``step`` as
        float32)."""
        saved_groups = deepcopy(state_dict["param_groups"])
        group = self.param_groups[0]
        if len(saved_groups) != 1:
            raise ValueError("loaded state dict has a different number of parameter groups")
        if len(saved_groups[0]["params"]) != len(group["params"]):
            raise ValueError("loaded state dict contains a parameter group that doesn't match the size of "
                             "optimizer's group")
        saved = saved_groups[0]
        for flag in ("amsgrad", "maximize", "capturable", "differentiable", "decoupled_weight_decay"):
            if saved.get(flag):
                raise ValueError(f"loaded optimizer state has {flag}=True; this Adam supports only {flag}=False")
        id_map = dict(zip(saved["params"], group["params"], strict=True))
        state: defaultdict[torch.Tensor, dict[str, Any]] = defaultdict(dict)
        for key, slot in state_dict["state"].items():
            param = id_map.get(key)
            if param is None:
                state[key] = slot
                continue
            state[param] = {name: _cast(param, name, value) for name, value in slot.items()}
        saved.update({k: v for k, v in group.items() if k not in saved})
        saved["params"] = group["params"]
        saved["betas"] = tuple(saved["betas"])
        saved["fused"] = True  # what step() runs, whatever wrote the state
        self.state = state  # a new object: the agent's cached lists see it changed
        self.param_groups = [saved]


def _cast(param: torch.Tensor, name: str, value: Any) -> Any:
    if not isinstance(value, torch.Tensor):
        return (torch.tensor(float(value), dtype=torch.float32, device=param.device) if name == "step"
                else value)
    if name == "step":
        return value.to(dtype=torch.float32, device=param.device)
    if param.is_floating_point():
        return value.to(dtype=param.dtype, device=param.device)
    return value.to(device=param.device)
