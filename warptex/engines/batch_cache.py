"""What an engine keeps per camera batch (G-buffers, uv maps) between calls, and for how long.

An optimizer renders the same camera batches hundreds of times, so their buffers are worth
keeping; but a search over candidate cameras (reframing on the silhouettes) asks for a batch
once per candidate, and a batch whose cameras were recentred is never asked for again. At the
paper's 36 x 1024^2 one batch's G-buffer and uv map are about 2.6 GB: kept like the rest, the
seven candidates of one reframing had tripled the run's peak memory (23.9 GiB on an H200).

So a batch is kept from its second call in a row on; a batch called once holds the one trial
slot until a call for any other batch (a search holds one candidate's buffers at a time). A batch
that comes back after losing the trial slot (the optimizer's batches of `views_per_step`, taken
in turn) is remembered by its key and kept from then on, rebuilt once. A kept batch not called
in `stale_after` calls (plus four per kept batch) is dropped: the cameras recentring replaced.
Dropping only frees the cache's reference: whoever still holds a uv map keeps it alive, and a
dropped batch asked for again is rebuilt, bit for bit the same.
"""
from __future__ import annotations

from collections import OrderedDict


GHOSTS = 256  # keys remembered after losing the trial slot (a key is a few hundred bytes)


class BatchCache:
    """Slots (dicts an engine fills) per camera-batch key; one `slot` call per engine call."""

    def __init__(self, keep: int = 32, stale_after: int = 16):
        self.keep = int(keep)
        """The most batches kept at once (the least recently used go first)."""
        self.stale_after = int(stale_after)
        """Engine calls of other batches after which an unused kept batch is dropped (plus four
        per kept batch)."""
        self._kept: dict = {}  # key -> [slot, tick of its last use]
        self._trial = None  # (key, slot) of the last batch, seen only once
        self._ghosts: OrderedDict = OrderedDict()  # keys of the batches that lost the trial slot
        self._tick = 0

    def slot(self, key) -> dict:
        """The slot of `key` (empty when its buffers must be built), counting one use of it."""
        self._tick += 1
        if self._trial is not None and self._trial[0] != key:
            self._drop_trial()  # a batch used once and not again at once is not in use (yet)
        if key in self._kept:
            entry = self._kept[key]
            entry[1] = self._tick
            slot = entry[0]
        elif self._trial is not None and self._trial[0] == key:
            slot = self._trial[1]
            self._trial = None
            self._kept[key] = [slot, self._tick]
        elif key in self._ghosts:  # seen before, so it is in use: keep it this time
            del self._ghosts[key]
            slot = {}
            self._kept[key] = [slot, self._tick]
        else:
            slot = {}
            self._trial = (key, slot)
        # Batches in turn are each used within (batches - 1) x 3 calls (an optimizer step makes up
        # to three calls of its batch: the image and the two perturbed renders).
        limit = self.stale_after + 4 * len(self._kept)
        for k in [k for k, (_, t) in self._kept.items() if self._tick - t > limit]:
            del self._kept[k]
        while len(self._kept) > self.keep:
            del self._kept[min(self._kept, key=lambda k: self._kept[k][1])]
        return slot

    def _drop_trial(self) -> None:
        """The trial batch's buffers go; its key is remembered, so it is kept if it comes back."""
        self._ghosts[self._trial[0]] = None
        while len(self._ghosts) > GHOSTS:
            self._ghosts.popitem(last=False)
        self._trial = None

    def slots(self) -> list[dict]:
        """Every slot held now (kept ones first)."""
        return [s for s, _ in self._kept.values()] + ([self._trial[1]] if self._trial else [])

    def __len__(self) -> int:
        return len(self._kept) + (self._trial is not None)

    def clear(self) -> None:
        self._kept.clear()
        self._ghosts.clear()
        self._trial = None
