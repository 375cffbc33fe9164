"""The buffer pool's bookkeeping: which light slots are re-rendered this frame (paper, Tables 1-2).

A slot holds the key of the light state it was last rendered with. A slot is dirty when its
light's key or the geometry version changed. The RSM atlas and the two shadow atlases each keep
a SlotPool, and one LightPlan a frame decides for all of them at once, by light: every slot names
its light, numbered alike in every pool (Frame.rsm_lights, shadow_lights, spot_shadow_lights), and
of the lights with dirty slots in any pool at most `budget` are re-rendered per frame, oldest
first across all pools (a light's age: the frame its oldest dirty slot was rendered in, one
clock for every pool, Frame.frame_index). A light chosen re-renders its dirty slots in every
pool in that frame (an area-light sample's 3 RSM tiles and 5 shadow maps, a point light's 6 cube
faces of each kind, a sun's RSM and shadow map), so no light is lit by a shadow map of one of its
states and sends VPLs from an RSM of another; a light with maps of one kind only (a spot without
shadows) costs the budget the same one light. Slots never rendered always render and cost no
budget (a frame must not sample an empty map), and so do the dirty slots of their light in the
other pools. With caching off every slot renders.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Slot:
    key: object = None
    geometry: object = -1  # the version of what it saw of the meshes (GpuScene.rsm_version, shadow_version)
    frame: int = -1  # frame number it was rendered in (LightPlan.frame); -1 never
    payload: object = None  # what the renderer stored with it (e.g. the light matrix used)


class SlotPool:
    def __init__(self) -> None:
        self.slots: list[Slot] = []
        self.stale = 0  # dirty slots the last plan left for later frames (over the budget)

    def fit(self, n: int) -> None:
        """n slots: made anew (never rendered) when the count changed."""
        if n != len(self.slots):
            self.slots = [Slot() for _ in range(n)]

    def dirty(self, keys: list, geometry_version) -> list[int]:
        """The rendered slots whose light or geometry changed."""
        return [i for i, s in enumerate(self.slots)
                if s.frame >= 0 and (s.key != keys[i] or s.geometry != geometry_version)]

    def invalidate(self) -> None:
        """Forget every slot's content (its storage was reallocated)."""
        self.slots = [Slot() for _ in self.slots]

    def forget_changed(self, keys: list, geometry_version) -> None:
        """Forget the slots whose light or geometry changed, for a pool out of use this frame (the
        RSMs with indirect light off): when it is back they render as never rendered, and their
        lights' other maps with them, so that its maps and the others' are of one light state."""
        self.fit(len(keys))
        for i in self.dirty(keys, geometry_version):
            self.slots[i] = Slot()
        self.stale = 0

    def mark(self, index: int, key, geometry_version, frame: int, payload=None) -> None:
        s = self.slots[index]
        s.key, s.geometry, s.frame, s.payload = key, geometry_version, frame, payload


@dataclass
class PoolUse:
    """A pool's part in a frame's LightPlan: its slots' keys this frame, the geometry version
    they see, and each slot's light (the same number for a light in every pool)."""
    pool: SlotPool
    keys: list
    geometry: object
    lights: list


class LightPlan:
    """One frame's choice of the lights whose maps re-render, for every pool at once (module
    docstring). todo(pool): the slots of that pool to render this frame."""

    def __init__(self, uses: list[PoolUse], budget: int | None, cache: bool = True, frame: int = 0):
        self.frame = frame
        fresh, ages, dirty = set(), {}, []
        for u in uses:
            u.pool.fit(len(u.keys))
            fresh |= {u.lights[i] for i, s in enumerate(u.pool.slots) if s.frame < 0}
            d = u.pool.dirty(u.keys, u.geometry) if cache else range(len(u.keys))
            dirty.append(set(d))
            for i in d:
                light, age = u.lights[i], u.pool.slots[i].frame
                ages[light] = min(age, ages.get(light, age))
        # oldest first; ties in light order (the directional lights, then the spots)
        waiting = sorted((age, light) for light, age in ages.items() if light not in fresh)
        taken = waiting if budget is None or not cache else waiting[:budget]
        self.chosen = fresh | {light for _, light in taken}  # the lights whose dirty slots render
        self.stale_lights = len(waiting) - len(taken)  # lights left stale, for later frames
        self._todo: dict[int, list[int]] = {}
        self.rendered: set = set()  # the lights with a slot rendered this frame, in any pool
        for u, d in zip(uses, dirty):
            todo = [i for i, s in enumerate(u.pool.slots) if s.frame < 0 or (i in d and u.lights[i] in self.chosen)]
            u.pool.stale = len(d) - sum(1 for i in todo if i in d)
            self._todo[id(u.pool)] = todo
            self.rendered |= {u.lights[i] for i in todo}

    def todo(self, pool: SlotPool) -> list[int]:
        """The slots of `pool` (one of the plan's) to render this frame, in slot order."""
        return self._todo[id(pool)]
