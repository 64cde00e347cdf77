"""The optimiser and the early stopping of the training loop.

:class:`Adam` is Adam with L2 weight decay and a StepLR schedule; :class:`EarlyStopping` tracks
the best validation loss and says when ``patience`` epochs have passed without beating it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch


@dataclass
class EarlyStopping:
    """The best validation loss so far, and whether ``patience`` epochs have passed without beating it.

    Only a strictly lower, finite loss is an improvement; ``patience`` 0 never stops.
    """

    patience: int = 0
    best_loss: float = math.inf
    best_epoch: int = 0  # 0: no finite validation loss seen yet

    def update(self, epoch: int, loss: float) -> bool:
        """Record ``epoch``'s validation loss; True when it is the new best."""
        if math.isfinite(loss) and loss < self.best_loss:
            self.best_loss, self.best_epoch = float(loss), int(epoch)
            return True
        return False

    def should_stop(self, epoch: int) -> bool:
        return self.patience > 0 and self.best_epoch > 0 and epoch - self.best_epoch >= self.patience


# Kept over torch.optim.Adam: same steps, without its ~2 s start-up a process (benchmarks/bench_optim.py).
class Adam:
    """Adam with L2 weight decay and a StepLR schedule: ``torch.optim.Adam(fused=True)``'s update
    and StepLR's decay, step for step.

    Written out because every torch.optim optimizer imports torch's compiler when it is
    built, some 2 s per training process, more than the whole fit takes on a small dataset.
    The fused kernel updates each parameter in one pass; the single-tensor update makes seven
    over 1.4 M weights and took some 30% of a fit on the CPU, and foreach=True three times
    the fused step's time.
    """

    def __init__(self, params, lr: float, weight_decay: float = 0.0, betas=(0.9, 0.999), eps: float = 1e-8,
                 step_size: int = 1, gamma: float = 1.0):
        self.params = [p for p in params if p.requires_grad]
        self.lr, self.weight_decay, self.betas, self.eps = lr, weight_decay, betas, eps
        self.step_size, self.gamma = step_size, gamma
        self.epochs = 0
        self.exp_avg = [torch.zeros_like(p) for p in self.params]
        self.exp_avg_sq = [torch.zeros_like(p) for p in self.params]
        # One step count per parameter, as a float tensor on its device: what the kernel reads.
        self.state_steps = [torch.zeros((), dtype=torch.float32, device=p.device) for p in self.params]

    def zero_grad(self) -> None:
        for param in self.params:
            param.grad = None

    @torch.no_grad()
    def step(self) -> None:
        live = [k for k, param in enumerate(self.params) if param.grad is not None]
        steps = [self.state_steps[k] for k in live]
        for step in steps:
            step.add_(1)
        beta1, beta2 = self.betas
        torch._fused_adam_(
            [self.params[k] for k in live],
            [self.params[k].grad for k in live],
            [self.exp_avg[k] for k in live],
            [self.exp_avg_sq[k] for k in live],
            [],
            steps,
            lr=self.lr,
            beta1=beta1,
            beta2=beta2,
            weight_decay=self.weight_decay,
            eps=self.eps,
            amsgrad=False,
            maximize=False,
        )

    def end_epoch(self) -> None:
        """StepLR: the learning rate times gamma every ``step_size`` epochs (multiplied, as StepLR does)."""
        self.epochs += 1
        if self.epochs % self.step_size == 0:
            self.lr *= self.gamma

