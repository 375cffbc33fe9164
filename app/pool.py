"""The buffer pool's bookkeeping: which light slots are re-rendered this frame (paper, Tables 1-2).

A slot holds the key of the light state it was last rendered with. A slot is dirty when its
light's key or the geometry version changed. Slots never rendered are always rendered (a frame
must not sample an empty map); of the other dirty slots those of at most `budget` lights are
re-rendered per frame, oldest first, and the rest keep last frame's maps (one budget over
several pools: shared_budgets). The budget counts lights: where slots
are grouped (an area-light sample's 3 RSM tiles, its 5 shadow maps; a point light's 6 cube faces) a light's dirty slots render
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

    def plan(self, keys: list, geometry_version, budget: int | None, cache: bool = True, groups: list | None = None) -> list[int]:
        """Indices of the slots to render this frame for lights with these keys. groups: each
        slot's light (slots of one light share a value; default: a light a slot); the budget
        counts lights, and a light's dirty slots render in one frame."""
        if len(keys) != len(self.slots):
            self.slots = [Slot() for _ in keys]
        self.stale = 0
        groups = range(len(keys)) if groups is None else groups
        if not cache:
            todo = list(range(len(keys)))
        else:
            empty = [i for i, s in enumerate(self.slots) if s.frame < 0]
            dirty = self._dirty(keys, geometry_version)
            lights = list(dict.fromkeys(groups[i] for i in dirty))  # oldest first
            if budget is not None:
                taken = set(lights[:budget])
                chosen = [i for i in dirty if groups[i] in taken]
                self.stale = len(dirty) - len(chosen)
                dirty = chosen
            todo = sorted(empty + dirty)
        return todo

    def _dirty(self, keys: list, geometry_version) -> list[int]:
        """The rendered slots whose light or geometry changed, oldest first (by the frame each was
        rendered in; ties in slot order)."""
        dirty = [i for i, s in enumerate(self.slots)
                 if s.frame >= 0 and (s.key != keys[i] or s.geometry != geometry_version)]
        return sorted(dirty, key=lambda i: self.slots[i].frame)

    def dirty_ages(self, keys: list, geometry_version, groups: list | None = None) -> list[int]:
        """The frame each light with dirty slots was last rendered in (its oldest slot's), oldest
        first, in the order plan() takes them: for one budget shared by several pools (shared_budgets)."""
        if len(keys) != len(self.slots):
            return []  # plan() makes the slots anew: all render, none costs the budget
        groups = range(len(keys)) if groups is None else groups
        ages: dict = {}
        for i in self._dirty(keys, geometry_version):
            ages.setdefault(groups[i], self.slots[i].frame)
        return list(ages.values())

    def invalidate(self) -> None:
        """Forget every slot's content (its storage was reallocated)."""
        self.slots = [Slot() for _ in self.slots]

    def mark(self, index: int, key, geometry_version, payload=None) -> None:
        s = self.slots[index]
        s.key, s.geometry, s.frame, s.payload = key, geometry_version, self.frame, payload

    def end_frame(self, rendered: list[int]) -> None:
        self.rendered_last = list(rendered)
        self.frame += 1


def shared_budgets(ages: list[list[int]], budget: int | None, cache: bool = True) -> list[int | None]:
    """One budget of lights for several pools (the shadow pass's directional and spot atlases):
    each pool's share, the oldest lights first across them all (ties to the earlier pool), from
    each pool's SlotPool.dirty_ages. Spent pool by pool, the directional atlas first, a sky's dome
    lights that changed every frame (a moving sun) took the whole budget every frame and the spots'
    shadow maps were never re-rendered."""
    if budget is None or not cache:
        return [budget] * len(ages)
    order = sorted((age, p) for p, a in enumerate(ages) for age in a)[:budget]
    return [sum(1 for _, q in order if q == p) for p in range(len(ages))]
