"""Adam for the Gaussian fit, without the cost of ``torch.optim``'s first use.

``torch.optim.Optimizer.__init__`` imports ``torch._dynamo`` on its first call: 1.4 s of
the first fit in a process (every ``fgs run``), measured on the 2-core machine, longer than
twenty of the fit's iterations. ``Adam`` here makes the update of ``torch.optim.Adam``'s
single-tensor path (the one it takes for CPU tensors) with the same operations in the same
order, so the fitted parameters are the same to the bit (tests/plugins/fgs_gaussian/
test_adam.py). Only what the fit uses: parameter groups with their own learning rate, betas
(0.9, 0.999), ``eps``; no weight decay, amsgrad or maximize.
"""

from __future__ import annotations

from typing import Any, Sequence

__all__ = ["Adam"]


class Adam:
    """``groups``: (parameter tensors, learning rate) pairs; the interface the fit uses of
    ``torch.optim.Adam`` (``zero_grad(set_to_none=True)``, ``step()``)."""

    def __init__(self, groups: Sequence[tuple[Sequence[Any], float]], eps: float = 1e-8,
                 betas: tuple[float, float] = (0.9, 0.999)) -> None:
        self.groups = [(list(params), float(lr)) for params, lr in groups]
        self.eps = float(eps)
        self.beta1, self.beta2 = float(betas[0]), float(betas[1])
        self.state: dict[int, dict] = {}  # id(parameter) -> step, exp_avg, exp_avg_sq

    def zero_grad(self, set_to_none: bool = True) -> None:
        for params, _ in self.groups:
            for p in params:
                if p.grad is None:
                    continue
                if set_to_none:
                    p.grad = None
                else:
                    p.grad.detach_().zero_()

    def step(self) -> None:
        import torch

        beta1, beta2, eps = self.beta1, self.beta2, self.eps
        with torch.no_grad():
            for params, lr in self.groups:
                for p in params:
                    grad = p.grad
                    if grad is None:
                        continue
                    st = self.state.get(id(p))
                    if st is None or st["param"] is not p:
                        st = self.state[id(p)] = {
                            "param": p,
                            "step": torch.tensor(0.0, dtype=torch.float32),
                            "exp_avg": torch.zeros_like(p, memory_format=torch.preserve_format),
                            "exp_avg_sq": torch.zeros_like(p, memory_format=torch.preserve_format),
                        }
                    step_t, exp_avg, exp_avg_sq = st["step"], st["exp_avg"], st["exp_avg_sq"]
                    step_t += 1
                    exp_avg.lerp_(grad, 1 - beta1)
                    exp_avg_sq.mul_(beta2).addcmul_(grad, grad, value=1 - beta2)
                    step = step_t.item()
                    bias_correction1 = 1 - beta1**step
                    bias_correction2 = 1 - beta2**step
                    step_size = lr / bias_correction1
                    bias_correction2_sqrt = bias_correction2**0.5
                    denom = (exp_avg_sq.sqrt() / bias_correction2_sqrt).add_(eps)
                    p.addcdiv_(exp_avg, denom, value=-step_size)
