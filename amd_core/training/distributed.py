"""Data-parallel training through torch.distributed, as torchrun launches it.

Without torchrun's environment (RANK / WORLD_SIZE) training runs in one process and every
helper here is a no-op, so the trainer has one code path. With it, gloo is used on the CPU and
nccl on CUDA, and the model is wrapped in DistributedDataParallel.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass

import torch
import torch.distributed as dist


@dataclass(frozen=True)
class ProcessGroup:
    """Where this process stands in the data-parallel group."""

    rank: int = 0
    world_size: int = 1
    local_rank: int = 0
    device: torch.device = torch.device("cpu")
    initialised_here: bool = False

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    @property
    def distributed(self) -> bool:
        return self.world_size > 1


def launched_by_torchrun() -> bool:
    return "RANK" in os.environ and "WORLD_SIZE" in os.environ


def setup_process_group(prefer_cuda: bool = True) -> ProcessGroup:
    """Joins torchrun's group when launched by it; otherwise describes a single process."""
    use_cuda = prefer_cuda and torch.cuda.is_available()
    if not launched_by_torchrun() or int(os.environ["WORLD_SIZE"]) <= 1:
        device = torch.device("cuda") if use_cuda else torch.device("cpu")
        return ProcessGroup(device=device)
    rank = int(os.environ["RANK"])
    world_size = int(os.environ["WORLD_SIZE"])
    local_rank = int(os.environ.get("LOCAL_RANK", rank))
    if use_cuda:
        torch.cuda.set_device(local_rank)
        device = torch.device("cuda", local_rank)
    else:
        device = torch.device("cpu")
    initialised_here = False
    if not dist.is_initialized():
        dist.init_process_group(backend="nccl" if use_cuda else "gloo")
        initialised_here = True
    return ProcessGroup(rank, world_size, local_rank, device, initialised_here)


def teardown_process_group(group: ProcessGroup) -> None:
    if group.initialised_here and dist.is_initialized():
        dist.destroy_process_group()


def wrap_model(model: torch.nn.Module, group: ProcessGroup) -> torch.nn.Module:
    """DDP-wraps the model in a group of several processes; returns it unchanged otherwise."""
    if not group.distributed:
        return model
    device_ids = [group.device.index] if group.device.type == "cuda" else None
    # Some parameters (e.g. the past-motion path on single-segment batches) may get no gradient.
    return torch.nn.parallel.DistributedDataParallel(
        model, device_ids=device_ids, find_unused_parameters=True
    )


def unwrap_model(model: torch.nn.Module) -> torch.nn.Module:
    return model.module if isinstance(model, torch.nn.parallel.DistributedDataParallel) else model


def barrier(group: ProcessGroup) -> None:
    if group.distributed:
        dist.barrier()


def mean_across(value: float, group: ProcessGroup) -> float:
    """The mean of a scalar over all ranks (validation losses, logged training loss)."""
    if not group.distributed:
        return float(value)
    tensor = torch.tensor([float(value)], dtype=torch.float64, device=group.device)
    dist.all_reduce(tensor, op=dist.ReduceOp.SUM)
    return float(tensor.item()) / group.world_size


def broadcast_model(model: torch.nn.Module, group: ProcessGroup) -> None:
    """Gives every rank rank 0's weights (DDP does it on wrapping; this is for EMA copies)."""
    if not group.distributed:
        return
    with torch.no_grad():
        for tensor in list(model.parameters()) + list(model.buffers()):
            dist.broadcast(tensor.data, src=0)


def weights_digest(model: torch.nn.Module) -> str:
    """sha256 of every parameter and buffer, to compare replicas."""
    digest = hashlib.sha256()
    for name, tensor in sorted(model.state_dict().items()):
        digest.update(name.encode())
        digest.update(tensor.detach().cpu().contiguous().numpy().tobytes())
    return digest.hexdigest()


def replica_digests(model: torch.nn.Module, group: ProcessGroup) -> list[str]:
    """Every rank's weights digest (all ranks must call it); one entry in a single process."""
    mine = weights_digest(model)
    if not group.distributed:
        return [mine]
    gathered: list[str | None] = [None] * group.world_size
    dist.all_gather_object(gathered, mine)
    return [str(d) for d in gathered]
