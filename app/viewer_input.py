"""Camera control for the viewer, without OpenGL or glfw: fly and orbit modes, recorded paths.

Units: metres and seconds; speeds in m/s; angles in radians unless a name says `_deg`. Mouse
deltas are in window pixels (x right, y down). Movement is velocity x dt, so any split of the
same time into frames ends at the same place.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .camera import FOV_DEG
from .errors import UserError
from .scene import Camera

FLY, ORBIT = "fly", "orbit"

# Held actions -> (axis, sign): axis 0 forward, 1 right, 2 world up.
MOVES = {
    "forward": (0, +1.0), "back": (0, -1.0),
    "right": (1, +1.0), "left": (1, -1.0),
    "up": (2, +1.0), "down": (2, -1.0),
}
FAST_FACTOR = 4.0  # Shift
SCROLL_SPEED_STEP = 1.25  # fly: speed x this per scroll notch
SCROLL_ZOOM_STEP = 0.9  # orbit: distance to the pivot x this per notch toward it
MAX_PITCH = math.radians(89.0)  # keeps the view direction off the up axis


def _unit(v) -> np.ndarray:
    v = np.asarray(v, np.float64)
    n = float(np.linalg.norm(v))
    if n < 1e-12:
        raise ValueError("zero vector")
    return v / n


def _rotate(v: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """v rotated by `angle` radians about the unit `axis` (Rodrigues, right-handed)."""
    c, s = math.cos(angle), math.sin(angle)
    return v * c + np.cross(axis, v) * s + axis * float(np.dot(axis, v)) * (1.0 - c)


class CameraController:
    """A camera pose driven by input.

    fly: W/S along the view direction, A/D sideways, Q/E along the world up (Q up, E down);
    look turns the view while the right button is held; scroll scales the speed.
    orbit: a left drag turns the camera rigidly about `pivot` (the scene centre), so a camera
    that looks at the pivot keeps looking at it; scroll moves toward / away from the pivot.
    """

    look_sensitivity = 0.003  # radians per pixel
    orbit_sensitivity = 0.006  # radians per pixel

    def __init__(self, home: Camera, pivot, scene_radius: float, speed: float | None = None):
        self.home = home
        self.world_up = _unit(home.up)
        self.pivot = np.asarray(pivot, np.float64)
        self.scene_radius = max(float(scene_radius), 1e-3)
        self.base_speed = float(speed) if speed is not None else 0.5 * self.scene_radius  # m/s
        self.mode = FLY
        self.held: set[str] = set()
        self.reset()

    # -- state -------------------------------------------------------------------------------
    def reset(self) -> None:
        """Back to the scene's camera and speed (R). The mode stays."""
        self.position = np.asarray(self.home.position, np.float64).copy()
        offset = np.asarray(self.home.target, np.float64) - self.position
        self.focus = float(np.linalg.norm(offset))  # metres to the target along the view
        self.forward = _unit(offset)
        self.fov_y = float(self.home.fov_y)
        self.speed = self.base_speed

    def toggle_mode(self) -> str:
        """Tab: fly <-> orbit. The pose is kept; returns the new mode."""
        self.mode = ORBIT if self.mode == FLY else FLY
        return self.mode

    @property
    def right(self) -> np.ndarray:
        r = np.cross(self.forward, self.world_up)
        n = float(np.linalg.norm(r))
        if n < 1e-9:  # looking straight along up: any horizontal right will do
            r = np.cross(self.forward, [1.0, 0.0, 0.0] if abs(self.world_up[0]) < 0.9 else [0.0, 0.0, 1.0])
            n = float(np.linalg.norm(r))
        return r / n

    def pitch(self) -> float:
        """Elevation of the view direction above the horizon, radians."""
        return math.asin(max(-1.0, min(1.0, float(np.dot(self.forward, self.world_up)))))

    def camera(self) -> Camera:
        """The scene Camera for this pose (target = position + forward x focus distance)."""
        return Camera(self.position.copy(), self.position + self.forward * self.focus, self.world_up.copy(), self.fov_y)

    def set_pose(self, position, target) -> None:
        self.position = np.asarray(position, np.float64).copy()
        offset = np.asarray(target, np.float64) - self.position
        self.focus = max(float(np.linalg.norm(offset)), 1e-6)
        self.forward = _unit(offset)

    # -- input -------------------------------------------------------------------------------
    def press(self, action: str) -> None:
        self.held.add(action)

    def release(self, action: str) -> None:
        self.held.discard(action)

    def release_all(self) -> None:
        self.held.clear()

    def velocity(self) -> np.ndarray:
        """World-space velocity (m/s) from the held actions, fly mode."""
        axes = np.zeros(3)
        for a in self.held:
            if a in MOVES:
                i, sgn = MOVES[a]
                axes[i] += sgn
        if not np.any(axes):
            return np.zeros(3)
        d = axes[0] * self.forward + axes[1] * self.right + axes[2] * self.world_up
        n = float(np.linalg.norm(d))
        if n < 1e-12:
            return np.zeros(3)
        speed = self.speed * (FAST_FACTOR if "fast" in self.held else 1.0)
        return d / n * speed  # diagonals are no faster than straight moves

    def update(self, dt: float) -> None:
        """Advance dt seconds: fly mode moves by velocity x dt; orbit mode ignores the keys."""
        if dt <= 0 or self.mode != FLY:
            return
        self.position = self.position + self.velocity() * dt

    def look(self, dx: float, dy: float) -> None:
        """Turn the view by a mouse move of (dx, dy) pixels: right turns right, up looks up."""
        yaw = -dx * self.look_sensitivity
        self.forward = _unit(_rotate(self.forward, self.world_up, yaw))
        p0 = self.pitch()
        p1 = max(-MAX_PITCH, min(MAX_PITCH, p0 - dy * self.look_sensitivity))
        self.forward = _unit(_rotate(self.forward, self.right, p1 - p0))

    def orbit(self, dx: float, dy: float) -> None:
        """Turn the camera rigidly about the pivot by a drag of (dx, dy) pixels."""
        yaw = -dx * self.orbit_sensitivity
        rel = self.position - self.pivot
        rel = _rotate(rel, self.world_up, yaw)
        self.forward = _unit(_rotate(self.forward, self.world_up, yaw))
        p0 = self.pitch()
        # dragging down lifts the camera over the pivot (it looks further down)
        p1 = max(-MAX_PITCH, min(MAX_PITCH, p0 - dy * self.orbit_sensitivity))
        axis = self.right
        rel = _rotate(rel, axis, p1 - p0)
        self.forward = _unit(_rotate(self.forward, axis, p1 - p0))
        self.position = self.pivot + rel

    def scroll(self, dy: float) -> None:
        """Scroll notches: fly scales the speed, orbit moves toward (dy > 0) or away from the pivot."""
        if self.mode == FLY:
            lo, hi = 1e-3 * self.scene_radius, 100.0 * self.scene_radius
            self.speed = min(hi, max(lo, self.speed * SCROLL_SPEED_STEP ** dy))
        else:
            rel = self.position - self.pivot
            dist = float(np.linalg.norm(rel))
            new = min(100.0 * self.scene_radius, max(1e-3 * self.scene_radius, dist * SCROLL_ZOOM_STEP ** dy))
            if dist > 1e-12:
                self.position = self.pivot + rel * (new / dist)


# ------------------------------------------------------------------------------------------
# Recorded camera paths (P records, --camera-path replays)


@dataclass
class CameraPath:
    """Timed camera poses: t in seconds from the start, positions and targets in world metres."""

    times: list[float] = field(default_factory=list)
    positions: list[np.ndarray] = field(default_factory=list)
    targets: list[np.ndarray] = field(default_factory=list)
    up: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0, 0.0]))
    fov_y: float = 45.0
    scene: str = ""

    def add(self, t: float, camera: Camera) -> None:
        self.times.append(float(t))
        self.positions.append(np.asarray(camera.position, np.float64).copy())
        self.targets.append(np.asarray(camera.target, np.float64).copy())
        self.up = np.asarray(camera.up, np.float64).copy()
        self.fov_y = float(camera.fov_y)

    def __len__(self) -> int:
        return len(self.times)

    @property
    def duration(self) -> float:
        return self.times[-1] - self.times[0] if self.times else 0.0

    def at(self, t: float) -> Camera:
        """The pose at t seconds after the first sample, linearly interpolated, held at the ends."""
        if not self.times:
            raise ValueError("empty camera path")
        ts = np.asarray(self.times) - self.times[0]
        t = min(max(float(t), 0.0), float(ts[-1]))
        i = int(np.searchsorted(ts, t, side="right")) - 1
        i = min(max(i, 0), len(ts) - 1)
        if i == len(ts) - 1 or ts[i + 1] <= ts[i]:
            pos, tgt = self.positions[i], self.targets[i]
        else:
            a = (t - ts[i]) / (ts[i + 1] - ts[i])
            pos = self.positions[i] * (1 - a) + self.positions[i + 1] * a
            tgt = self.targets[i] * (1 - a) + self.targets[i + 1] * a
        return Camera(pos.copy(), tgt.copy(), self.up.copy(), self.fov_y)

    def to_json(self) -> dict:
        return {
            "scene": self.scene, "fov_y": self.fov_y, "up": self.up.tolist(),
            "samples": [{"t": round(t - self.times[0], 6), "position": p.tolist(), "target": q.tolist()}
                        for t, p, q in zip(self.times, self.positions, self.targets)],
        }

    def save(self, path) -> None:
        from .images import atomic_path

        with atomic_path(path) as tmp:
            Path(tmp).write_text(json.dumps(self.to_json(), indent=1) + "\n")

    @classmethod
    def load(cls, path) -> "CameraPath":
        """Read a path written by save(); a bad file is a UserError naming the file and the key."""
        p = Path(path)
        if p.is_dir():  # (it was "not found", beside the directory itself)
            raise UserError(f"{path}: is a directory, not a camera path file")
        if not p.is_file():
            raise UserError(f"{path}: camera path file not found")
        try:
            data = json.loads(p.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise UserError(f"{path}: not a JSON camera path ({exc})") from None
        except OSError as exc:  # (unreadable: a permission, an I/O error)
            raise UserError(f"{path}: camera path not read: {exc.strerror or exc}") from None

        def fail(key, why):
            raise UserError(f"{path}: {key}: {why}")

        def vec(v, key):
            if (not isinstance(v, list) or len(v) != 3
                    or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in v)):
                fail(key, f"expected a list of 3 numbers, got {v!r}")
            a = np.array(v, np.float64)
            if not np.all(np.isfinite(a)):
                fail(key, "has a non-finite value")
            return a

        if not isinstance(data, dict):
            fail("(top)", "expected an object with samples")
        samples = data.get("samples")
        if not isinstance(samples, list) or not samples:
            fail("samples", "expected a non-empty list")
        out = cls(scene=str(data.get("scene", "")))
        fov = data.get("fov_y", 45.0)
        if isinstance(fov, bool) or not isinstance(fov, (int, float)) or not (FOV_DEG[0] <= fov <= FOV_DEG[1]):
            fail("fov_y", f"expected degrees in {FOV_DEG[0]:g}..{FOV_DEG[1]:g}, got {fov!r}")
        out.fov_y = float(fov)
        out.up = vec(data.get("up", [0.0, 1.0, 0.0]), "up")
        if np.linalg.norm(out.up) < 1e-12:
            fail("up", "must not be the zero vector")
        last = -math.inf
        for i, s in enumerate(samples):
            if not isinstance(s, dict):
                fail(f"samples[{i}]", "expected an object with t, position, target")
            t = s.get("t")
            if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t):
                fail(f"samples[{i}].t", f"expected seconds, got {t!r}")
            if t < last:
                fail(f"samples[{i}].t", f"{t} is before the previous sample ({last})")
            last = t
            pos, tgt = vec(s.get("position"), f"samples[{i}].position"), vec(s.get("target"), f"samples[{i}].target")
            if np.linalg.norm(tgt - pos) < 1e-9:
                fail(f"samples[{i}].target", "equals position")
            out.times.append(float(t))
            out.positions.append(pos)
            out.targets.append(tgt)
        return out
