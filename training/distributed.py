# SPDX-License-Identifier: BSD-3-Clause
"""Data-parallel training across processes and machines (torchrun + DistributedDataParallel).

train.py calls setup() first: under torchrun (WORLD_SIZE > 1 in the environment) it joins the process
group (gloo on CPU, nccl on CUDA), otherwise it returns the single-process context and nothing here is used.

What keeps a run of W ranks equal to one process at the same global batch (tested in
tests/test_distributed.py):
* every rank walks the same global batch order and takes rows [r*B/W, (r+1)*B/W) of each sorted global batch,
  and the augmentation draws are made for the global batch and sliced the same way;
* BatchNorm statistics are over the global batch: GlobalBatchNorm (below) all-reduces the per-channel sums.
  torch 1.13's nn.SyncBatchNorm raises "SyncBatchNorm expected input tensor to be on GPU" for CPU tensors, so
  this one replaces it on both backends (one code path, tested on CPU/gloo);
* the hardest-in-batch loss sees the descriptors of the global batch: gather_rows() is an all_gather with
  gradient, so every rank evaluates the same global loss L; its backward sums the W identical gradient copies
  (W * dL/dx), DDP's all-reduce averages over W: exactly dL/dtheta for W = 2^k (scaling by a power of two is
  exact), i.e. only the order of the floating-point sums differs from one process.
"""
from __future__ import annotations

import datetime
import os
from dataclasses import dataclass
from typing import Optional

import torch
import torch.distributed as dist
import torch.distributed.nn.functional as dist_nn
import torch.nn as nn
import torch.nn.functional as F


@dataclass
class Context:
    """Where this process stands: rank among world ranks, its device, the backend ('' when single)."""
    rank: int = 0
    world: int = 1
    local_rank: int = 0
    device: torch.device = torch.device("cpu")
    backend: str = ""

    @property
    def distributed(self) -> bool:
        return self.world > 1

    @property
    def main(self) -> bool:
        """Rank 0: the one process that prints, logs, validates and writes checkpoints."""
        return self.rank == 0


def pick_device(name: str, local_rank: int = 0) -> torch.device:
    """--device auto|cpu|cuda: auto is CUDA when available; with several GPUs per node rank r uses GPU
    local_rank."""
    if name == "auto":
        name = "cuda" if torch.cuda.is_available() else "cpu"
    if name == "cuda":
        if not torch.cuda.is_available():
            raise ValueError("--device cuda: no CUDA device available")
        return torch.device("cuda", local_rank % torch.cuda.device_count())
    return torch.device("cpu")


def setup(device: str = "auto", timeout_minutes: float = 120.0) -> Context:
    """The single-process context, or (under torchrun, WORLD_SIZE > 1) the process group joined through
    the env:// rendezvous torchrun prepares (MASTER_ADDR, MASTER_PORT, RANK, WORLD_SIZE, LOCAL_RANK).
    The timeout covers rank 0's validation pauses, during which the other ranks wait."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    local_rank = int(os.environ.get("LOCAL_RANK", "0"))
    dev = pick_device(device, local_rank)
    if world <= 1:
        return Context(device=dev)
    backend = "nccl" if dev.type == "cuda" else "gloo"
    if dev.type == "cuda":
        torch.cuda.set_device(dev)
    if not dist.is_initialized():
        dist.init_process_group(backend, init_method="env://",
                                timeout=datetime.timedelta(minutes=timeout_minutes))
    return Context(rank=dist.get_rank(), world=dist.get_world_size(), local_rank=local_rank, device=dev,
                   backend=backend)


def teardown(ctx: Context) -> None:
    if ctx.distributed and dist.is_initialized():
        dist.destroy_process_group()


def gather_rows(x: torch.Tensor) -> torch.Tensor:
    """Rows of every rank concatenated in rank order, with gradient (all_gather; backward sums the
    gradients of all ranks' copies for this rank's rows)."""
    return torch.cat(dist_nn.all_gather(x.contiguous()), dim=0)


def agree(flag: bool, ctx: Context) -> bool:
    """Rank 0's decision for every rank (stops by wall clock must happen at the same step everywhere)."""
    if not ctx.distributed:
        return flag
    t = torch.tensor([1 if flag else 0], dtype=torch.int32,
                     device=ctx.device if ctx.backend == "nccl" else torch.device("cpu"))
    dist.broadcast(t, src=0)
    return bool(t.item())


class GlobalBatchNorm(nn.Module):
    """BatchNorm{2,3}d whose training-mode statistics are over the batches of all ranks (the global batch):
    per-channel sums (float64 accumulation) all-reduced with gradient, two passes (mean, then the centred
    sum of squares), biased variance to normalise, unbiased for the running variance, as nn.BatchNorm.
    Eval mode uses the running statistics (no communication). Same parameter and buffer names as
    nn.BatchNorm, so checkpoints and exports do not change."""

    def __init__(self, bn: nn.modules.batchnorm._BatchNorm):
        super().__init__()
        self.num_features, self.eps, self.momentum = bn.num_features, bn.eps, bn.momentum
        self.affine, self.track_running_stats = bn.affine, bn.track_running_stats
        self.weight: Optional[nn.Parameter] = bn.weight
        self.bias: Optional[nn.Parameter] = bn.bias
        self.register_buffer("running_mean", bn.running_mean)
        self.register_buffer("running_var", bn.running_var)
        self.register_buffer("num_batches_tracked", bn.num_batches_tracked)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not self.training and self.track_running_stats:
            return F.batch_norm(x, self.running_mean, self.running_var, self.weight, self.bias, False, 0.0,
                                self.eps)
        out_dtype = x.dtype
        if x.dtype not in (torch.float32, torch.float64):  # bf16/fp16 under autocast: normalise in float32
            x = x.float()
        dims = [0] + list(range(2, x.dim()))
        shape = [1, -1] + [1] * (x.dim() - 2)
        count = torch.tensor([x.numel() // x.size(1)], dtype=torch.float64, device=x.device)
        sums = dist_nn.all_reduce(torch.cat([x.sum(dims, dtype=torch.float64), count]))
        n = sums[-1]
        mean = sums[:-1] / n
        centred = x - mean.to(x.dtype).view(shape)
        var = dist_nn.all_reduce((centred * centred).sum(dims, dtype=torch.float64)) / n
        y = centred * torch.rsqrt(var + self.eps).to(x.dtype).view(shape)
        if self.affine:
            y = y * self.weight.view(shape) + self.bias.view(shape)
        if self.track_running_stats:
            with torch.no_grad():
                self.num_batches_tracked.add_(1)
                f = self.momentum if self.momentum is not None else 1.0 / float(self.num_batches_tracked)
                unbiased = var * (n / (n - 1).clamp(min=1.0))
                self.running_mean.mul_(1.0 - f).add_(mean.to(self.running_mean.dtype), alpha=f)
                self.running_var.mul_(1.0 - f).add_(unbiased.to(self.running_var.dtype), alpha=f)
        return y.to(out_dtype)


def convert_global_bn(module: nn.Module) -> nn.Module:
    """Replaces every BatchNorm{1,2,3}d in `module` (in place) by a GlobalBatchNorm sharing its tensors."""
    for name, child in module.named_children():
        if isinstance(child, nn.modules.batchnorm._BatchNorm):
            setattr(module, name, GlobalBatchNorm(child))
        else:
            convert_global_bn(child)
    return module
