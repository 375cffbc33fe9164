"""radiance: real-time one-bounce global illumination after Liu, Song and Wang (CSAE 2021)."""

from pathlib import Path

__version__ = "0.1.0"

#: Repository root: shaders/ and scenes/ live beside the package (editable install).
ROOT = Path(__file__).resolve().parent.parent
SHADER_DIR = ROOT / "shaders"
SCENE_DIR = ROOT / "scenes"
