"""Training on several processes (``torchrun``) or one: the process group, gradient averaging,
and the checks that keep the replicas equal. Each process trains on its own batches and the
gradients are averaged with ``all_reduce`` (gloo on CPU, NCCL on CUDA), as StyleGAN2-ADA does:
DistributedDataParallel's wrapper does not support the double backward of the R1 penalty."""

from __future__ import annotations

import os
from collections.abc import Iterable

import torch
import torch.distributed as dist
from torch import nn


class Distributed:
    """The process group under ``torchrun`` (one process otherwise): rank, size, and the
    gradient average that keeps the replicas equal."""

    def __init__(self) -> None:
        self.size = int(os.environ.get("WORLD_SIZE", "1"))
        self.rank = int(os.environ.get("RANK", "0"))
        cuda = torch.cuda.is_available()
        if cuda:
            local = int(os.environ.get("LOCAL_RANK", "0"))
            torch.cuda.set_device(local)
            self.device = torch.device("cuda", local)
        else:
            self.device = torch.device("cpu")
        if self.size > 1:
            dist.init_process_group("nccl" if cuda else "gloo")

    @property
    def main(self) -> bool:
        return self.rank == 0

    def average_gradients(self, parameters: Iterable[nn.Parameter]) -> None:
        if self.size == 1:
            return
        for p in parameters:
            if p.grad is not None:
                dist.all_reduce(p.grad)
                p.grad /= self.size

    def broadcast(self, modules: Iterable[nn.Module]) -> None:
        """Rank 0's parameters and buffers to every process."""
        if self.size == 1:
            return
        for module in modules:
            for t in module.state_dict().values():
                dist.broadcast(t, 0)

    def gather(self, obj: object) -> list:
        if self.size == 1:
            return [obj]
        out: list = [None] * self.size
        dist.all_gather_object(out, obj)
        return out

    def check_in_sync(self, module: nn.Module, name: str) -> None:
        """Raises if the replicas of ``module`` have drifted apart."""
        total = float(sum(p.double().sum() for p in module.state_dict().values()))
        sums = self.gather(total)
        if any(s != sums[0] for s in sums):
            raise RuntimeError(f"{name}: replicas differ across processes: {sums}")

    def close(self) -> None:
        if self.size > 1:
            dist.destroy_process_group()
