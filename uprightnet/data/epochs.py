"""What the training sources of random crops share (:class:`EpochCrops`): item ``i`` of epoch
``e`` is drawn from ``(seed, e, i)``, the same in any worker, and a new crop every epoch."""

from __future__ import annotations

__all__ = ["EpochCrops"]


class EpochCrops:
    """A source of ``length`` random crops an epoch; :class:`~uprightnet.data.datasets.TrainView`
    sets the epoch before each one (``set_epoch``)."""

    length: int
    epoch: int = 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def __len__(self) -> int:
        return self.length
