"""torch's private fast paths the learner uses, each with its public fallback.

``torch._foreach_*`` (one kernel launch for a list of tensors), ``torch._fused_adam_`` (Adam's fused kernel,
called on cached lists) and ``aten.threshold_backward`` (relu's derivative in one op) are not public API: a torch
release may rename or drop them. pyproject.toml pins the tested torch range; outside it, or wherever one of them
is missing, the functions below take the public route, which gives the same numbers
(``tests/test_torch_fallback.py`` runs both and compares).
"""

from __future__ import annotations

import torch


def _aten_threshold_backward():
    try:
        return torch.ops.aten.threshold_backward
    except (AttributeError, RuntimeError):
        return None


# The private callables found in this torch, or None; tests replace entries with None to force the fallbacks.
PRIVATE: dict[str, object] = {
    name: getattr(torch, name, None)
    for name in ("_foreach_norm", "_foreach_div_", "_foreach_add_", "_foreach_lerp_", "_foreach_copy_",
                 "_fused_adam_")
}
PRIVATE["threshold_backward"] = _aten_threshold_backward()


def has_fused_adam() -> bool:
    return PRIVATE["_fused_adam_"] is not None


def norms(tensors: list[torch.Tensor]) -> list[torch.Tensor]:
    """The L2 norm of each tensor."""
    f = PRIVATE["_foreach_norm"]
    return list(f(tensors)) if f is not None else [torch.linalg.vector_norm(t) for t in tensors]


def div_(tensors: list[torch.Tensor], divisor: torch.Tensor) -> None:
    f = PRIVATE["_foreach_div_"]
    if f is not None:
        f(tensors, divisor)
    else:
        for t in tensors:
            t.div_(divisor)


def add_(tensors: list[torch.Tensor], value: float) -> None:
    f = PRIVATE["_foreach_add_"]
    if f is not None:
        f(tensors, value)
    else:
        for t in tensors:
            t.add_(value)


def lerp_(targets: list[torch.Tensor], sources: list[torch.Tensor], weight: float) -> None:
    """targets += weight * (sources - targets), in place (a Polyak step)."""
    f = PRIVATE["_foreach_lerp_"]
    if f is not None:
        f(targets, sources, weight)
    else:
        for t, s in zip(targets, sources, strict=True):
            t.lerp_(s, weight)


def copy_(targets: list[torch.Tensor], sources: list[torch.Tensor]) -> None:
    f = PRIVATE["_foreach_copy_"]
    if f is not None:
        f(targets, sources)
    else:
        for t, s in zip(targets, sources, strict=True):
            t.copy_(s)


def relu_backward(grad: torch.Tensor, out: torch.Tensor) -> torch.Tensor:
    """The gradient through a relu from its output: ``grad`` where ``out`` > 0, else 0."""
    f = PRIVATE["threshold_backward"]
    if f is not None:
        return f(grad, out, 0)
    return torch.where(out > 0, grad, 0.0)


def fused_adam_(params, grads, exp_avgs, exp_avg_sqs, steps, group, grad_scale) -> None:
    """One step of Adam's fused kernel on cached lists (only called where ``has_fused_adam()``)."""
    add_(steps, 1)
    PRIVATE["_fused_adam_"](
        params, grads, exp_avgs, exp_avg_sqs, [], steps, amsgrad=False,
        lr=group["lr"], beta1=group["betas"][0], beta2=group["betas"][1], weight_decay=group["weight_decay"],
        eps=group["eps"], maximize=False, grad_scale=grad_scale, found_inf=None)
