"""Image regression: every built-in scene at 128x96 with default settings against its golden.

The goldens (tests/golden/<scene>.npy, float16 linear radiance) record what the renderer drew
when they were made; they are not ground truth (tests/test_reference.py checks that). After a
deliberate change to the image, regenerate them with `python3 -m pytest tests/test_golden.py
--update-golden` and look at the new ones before committing. On a failure the image, the golden
and the relative-error map are written under test-output/.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from app.scene import builtin_scenes
from conftest import save_failure

GOLDEN = Path(__file__).parent / "golden"
REL_TOL = 0.02  # per pixel: |image - golden| <= 2% of the golden ...
ABS_TOL = 1e-3  # ... + 0.1% of the golden's mean radiance (dark pixels)
OUTLIERS = 0.005  # fraction of pixels allowed outside the tolerance (0.5%)


def pixel_errors(img: np.ndarray, golden: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(relative error per pixel (H, W), mask of pixels outside the tolerance)."""
    img = np.asarray(img, np.float64)
    golden = np.asarray(golden, np.float64)
    diff = np.abs(img - golden).max(axis=-1)
    scale = np.abs(golden).max(axis=-1)
    allowed = REL_TOL * scale + ABS_TOL * max(float(golden.mean()), 1e-12)
    return diff / np.maximum(scale, 1e-12), diff > allowed


@pytest.mark.parametrize("name", builtin_scenes())
def test_golden(render, request, name):
    hdr = render(name).hdr()  # 128x96, default settings
    path = GOLDEN / f"{name}.npy"
    if request.config.getoption("--update-golden"):
        GOLDEN.mkdir(exist_ok=True)
        np.save(path, hdr.astype(np.float16))
        return
    if not path.is_file():
        pytest.fail(f"no golden for {name}: run pytest tests/test_golden.py --update-golden")
    golden = np.load(path).astype(np.float32)
    assert golden.shape == hdr.shape, f"golden {golden.shape} vs image {hdr.shape}"
    assert np.all(np.isfinite(hdr)), "the image has NaN or infinite pixels"
    rel, bad = pixel_errors(hdr, golden)
    frac = float(bad.mean())
    if frac > OUTLIERS:
        save_failure(f"golden_{name}", image=hdr, golden=golden, error=np.clip(rel, 0, 1))
    assert frac <= OUTLIERS, (f"{name}: {frac:.2%} of pixels differ from the golden by more than "
                              f"{REL_TOL:.0%} (allowed {OUTLIERS:.1%}); max relative error {rel.max():.3f}; "
                              f"images in test-output/golden_{name}.*.png")


def test_tolerance_catches_a_change():
    """The check itself: 1% brighter passes, a 5%-brighter patch of 1% of the image fails."""
    rng = np.random.default_rng(0)
    g = rng.uniform(0.1, 2.0, (96, 128, 3)).astype(np.float32)
    assert not pixel_errors(g * 1.01, g)[1].any()
    changed = g.copy()
    changed[:10, :13] *= 1.05
    assert pixel_errors(changed, g)[1].mean() > OUTLIERS
