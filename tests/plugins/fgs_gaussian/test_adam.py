"""The fit's Adam makes torch.optim.Adam's update, to the bit."""

import torch

from fgs_gaussian.adam import Adam


def _params(seed):
    g = torch.Generator().manual_seed(seed)
    return [torch.randn(300, 3, generator=g).requires_grad_(True), torch.randn(300, generator=g).requires_grad_(True)]


def _run(make, steps=25):
    params = _params(0)
    opt = make(params)
    g = torch.Generator().manual_seed(1)
    for it in range(steps):
        opt.zero_grad(set_to_none=True)
        loss = (params[0] ** 2 * torch.rand(300, 3, generator=g)).sum() + (params[1] ** 3).abs().sum()
        if it % 7 == 3:  # a step where one parameter has no gradient is skipped for it
            loss = (params[0] ** 2).sum()
        loss.backward()
        opt.step()
    return params


def test_the_same_parameters_as_torch_adam_after_many_steps():
    ours = _run(lambda p: Adam([([p[0]], 0.01), ([p[1]], 0.05)], eps=1e-15))
    theirs = _run(lambda p: torch.optim.Adam([{"params": [p[0]], "lr": 0.01}, {"params": [p[1]], "lr": 0.05}], eps=1e-15))
    for a, b in zip(ours, theirs):
        assert torch.equal(a.detach(), b.detach())
    assert not torch.equal(ours[0].detach(), _params(0)[0].detach())  # it did move them


def test_zero_grad_sets_the_gradients_to_none_and_step_counts():
    p = torch.ones(4, requires_grad=True)
    opt = Adam([([p], 0.1)])
    (p * 2).sum().backward()
    opt.step()
    opt.zero_grad()
    assert p.grad is None
    st = opt.state[id(p)]
    assert float(st["step"]) == 1.0 and torch.all(st["exp_avg"] != 0)
