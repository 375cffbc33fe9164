"""With/without ambient obscurance images and the obscurance + blur time.

    python3 bench/obscurance_images.py cave cornell --out docs/obscurance --width 640 --height 360
"""

import argparse
import statistics
import sys

from app import images
from app.bench import file_stems, md_cell
from app.context import create_context
from app.frame import Frame
from app.outputs import run_script
from app.scene import load_scene
from app.settings import Settings


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenes", nargs="+", metavar="SCENE", help="built-in scenes or scene files")
    ap.add_argument("--out", default="docs/obscurance", metavar="DIR", help="directory for the images, <stem>_{ao,no_ao,obscurance}.png (a scene file's stem; default %(default)s)")
    ap.add_argument("--width", type=int, default=640, metavar="PX", help="frame width (default %(default)s)")
    ap.add_argument("--height", type=int, default=360, metavar="PX", help="frame height (default %(default)s)")
    ap.add_argument("--repeat", type=int, default=5, metavar="N", help="timed frames, the mean printed (default %(default)s)")
    return run_script(run, ap.parse_args(), dirs=("out",))


def run(a, outs) -> None:
    out = outs.directory(a.out, "--out")
    ctx = create_context()
    print("| scene | obscurance + blur ms (median of %d) |" % a.repeat)
    print("| --- | --- |")
    stems = file_stems(a.scenes)
    for name in a.scenes:
        scene = load_scene(name)
        for ao in (True, False):
            f = Frame(ctx, scene, Settings(width=a.width, height=a.height, ao=ao))
            f.timing = True
            times = []
            for _ in range(a.repeat):
                f.render()
                times.append(f.timings["obscurance"])
            images.write_png(out / f"{stems[name]}_{'ao' if ao else 'no_ao'}.png", f.image())
            if ao:
                images.write_png(out / f"{stems[name]}_obscurance.png", images.normalized(f.read("obscurance_final")[..., 0], 0, 1))
                print(f"| {md_cell(name)} | {statistics.median(times) * 1e3:.1f} |")
            f.release()


if __name__ == "__main__":
    sys.exit(main())
