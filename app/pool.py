"""The buffer pool's bookkeeping: which light slots are re-rendered this frame (paper, Tables 1-2).

A slot holds the key of the light state it was last rendered with. A slot is dirty when its
light's key or the geometry version changed. Slots never rendered are always rendered (a frame
must not sample an empty map); of the other dirty slots at most `budget` are re-rendered per
frame, oldest first, and the rest keep last frame's maps. The budget counts lights: where slots
are grouped (an area-light sample's 3 RSM tiles, its 5 shadow maps) a light's dirty slots render
together, so no light is drawn from maps of two of its states. With caching off every slot renders.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Slot:
    key: object = None
    geometry: object = -1  # the version of what it saw of the meshes (GpuScene.rsm_version, shadow_version)
    frame: int = -1  # frame number it was rendered in; -1 never
    payload: object = None  # what the renderer stored with it (e.g. the light matrix used)


class SlotPool:
    def __init__(self) -> None:
        self.slots: list[Slot] = []
        self.frame = 0
        self.rendered_last: list[int] = []
        self.stale = 0  # dirty slots the last plan() left for later frames (over the budget)
        self.spent = 0  # lights the last plan() took of the budget (groups of its dirty slots)

    def plan(self, keys: list, geometry_version, budget: int | None, cache: bool = True, groups: list | None = None) -> list[int]:
        """Indices of the slots to render this frame for lights with these keys. groups: each
        slot's light (slots of one light share a value; default: a light a slot); the budget
        counts lights, and a light's dirty slots render in one frame."""
        if len(keys) != len(self.slots):
            self.slots = [Slot() for _ in keys]
        self.stale = self.spent = 0
        groups = range(len(keys)) if groups is None else groups
        if not cache:
            todo = list(range(len(keys)))
        else:
            empty = [i for i, s in enumerate(self.slots) if s.frame < 0]
            dirty = [i for i, s in enumerate(self.slots)
                     if s.frame >= 0 and (s.key != keys[i] or s.geometry != geometry_version)]
            dirty.sort(key=lambda i: self.slots[i].frame)
            lights = list(dict.fromkeys(groups[i] for i in dirty))  # oldest first
            if budget is not None:
                taken = set(lights[:budget])
                chosen = [i for i in dirty if groups[i] in taken]
                self.stale = len(dirty) - len(chosen)
                dirty = chosen
            self.spent = len({groups[i] for i in dirty})
            todo = sorted(empty + dirty)
        return todo

    def invalidate(self) -> None:
        """Forget every slot's content (its storage was reallocated)."""
        self.slots = [Slot() for _ in self.slots]

    def mark(self, index: int, key, geometry_version, payload=None) -> None:
        s = self.slots[index]
        s.key, s.geometry, s.frame, s.payload = key, geometry_version, self.frame, payload

    def end_frame(self, rendered: list[int]) -> None:
        self.rendered_last = list(rendered)
        self.frame += 1
