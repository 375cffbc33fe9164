"""The README's promises: its Python block runs as it stands, and its first command's options
exist (CI runs the second command, the tests, itself); and what the README and docs/ say of the
command line, the loader's formats and keys, and their own links, against the code."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from app import ROOT


def _python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)


def test_readme_python_block_runs():
    blocks = _python_blocks()
    assert len(blocks) == 1
    r = subprocess.run([sys.executable, "-c", blocks[0]], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "(240, 320, 3)" in r.stdout


def test_readme_first_command_parses():
    from app.cli import build_parser

    text = (ROOT / "README.md").read_text()
    cmd = re.search(r"radiance (capture [^\n]+)", text).group(1).split()
    args = build_parser().parse_args(cmd)
    assert args.command == "capture" and args.out and args.hdr


def test_validation_page_keeps_its_notes_when_remade(tmp_path):
    """docs/make_validation.py makes the tables again and keeps the page's hand-written notes (from
    its notes heading on) as the page holds them: sections added there are not lost."""
    import runpy

    ns = runpy.run_path(str(ROOT / "docs" / "make_validation.py"), run_name="not_main")
    page = (ROOT / "docs" / "validation.md").read_text()
    notes = ns["notes_of"](ROOT / "docs" / "validation.md")
    assert notes[0] == ns["NOTES_HEADING"] and any(line.startswith("### Averaging samples") for line in notes)
    assert page.endswith("\n".join(notes) + "\n")
    doc = tmp_path / "v.md"
    doc.write_text("# tables\n\nold table\n\n" + ns["NOTES_HEADING"] + "\n\n- a note added by hand\n")
    assert ns["notes_of"](doc) == [ns["NOTES_HEADING"], "", "- a note added by hand"]
    assert ns["notes_of"](tmp_path / "absent.md") == [ns["NOTES_HEADING"], ""]


def test_validation_references_only_writes_the_mean_for_compare(tmp_path, capsys):
    """make_validation.py --references-only writes each reference's mean of its halves beside
    the cache's .npz as .npy, so `radiance compare` can take it (docs/obscurance.md's commands)."""
    import runpy

    import numpy as np

    pytest.importorskip("mitsuba")
    ns = runpy.run_path(str(ROOT / "docs" / "make_validation.py"), run_name="not_main")
    g = ns["main"].__globals__
    g["reference"] = lambda scene, name, spp, direct_only, cache: (np.full((2, 3, 3), 1.0 + direct_only), None, 0.5)
    assert ns["main"](["--spp", "256", "--cache", str(tmp_path), "--references-only", "--scenes", "cornell"]) == 0
    out = capsys.readouterr().out
    for direct_only, depth in ((True, 2), (False, 3)):
        f = g["cache_file"](tmp_path, g["load_scene"]("cornell"), "cornell", 256, direct_only).with_suffix(".npy")
        assert f.name.endswith(f"_depth{depth}.npy") and str(f) in out
        assert np.array_equal(np.load(f), np.full((2, 3, 3), 1.0 + direct_only, np.float32))


# Doc drift the pages cannot keep by hand: flags, formats, scene-file keys and links, each against
# the code that defines them.

def _subcommand_options() -> dict[str, set[str]]:
    import argparse

    from app.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return {name: {o for a in sp._actions for o in a.option_strings if o.startswith("--")}
            for name, sp in sub.choices.items()}


def _pages() -> list:
    return [ROOT / "README.md"] + sorted((ROOT / "docs").rglob("*.md"))


def _named(flag: str, text: str) -> bool:
    return re.search(re.escape(flag) + r"(?![\w-])", text) is not None


def missing_capture_flags(readme: str) -> list[str]:
    """capture's options that the README (its table and its 'Useful capture options') leaves out."""
    return sorted(f for f in _subcommand_options()["capture"] - {"--help"} if not _named(f, readme))


def test_every_capture_flag_is_in_the_readme():
    """The README lists capture's options: a flag added to app/cli.py is named there too (--sun-spin,
    --vpl-seed, --vpl-eps and --rsm-size were not)."""
    assert missing_capture_flags((ROOT / "README.md").read_text()) == []


def test_every_flag_of_every_command_is_documented():
    """Each subcommand's flags are named in the README or a page of docs/ (--rsm-size and reference's
    --png, --seed and --quiet were named nowhere)."""
    assert undocumented_flags("\n".join(page.read_text() for page in _pages())) == []


def undocumented_flags(text: str) -> list[str]:
    """`SUB --flag` for each flag of each subcommand's --help that the text does not name."""
    return [f"{sub} {flag}" for sub, flags in _subcommand_options().items()
            for flag in sorted(flags - {"--help"}) if not _named(flag, text)]


def test_every_help_flag_is_in_the_readme_or_architecture():
    """What --help lists, the README or docs/architecture.md's command line names too, so a user
    needs no other page to find a flag (view's --no-vsync and --no-watch, bench's --dt and
    --markdown were only in docs/viewer.md and docs/benchmarks.md)."""
    text = (ROOT / "README.md").read_text() + (ROOT / "docs" / "architecture.md").read_text()
    assert undocumented_flags(text) == []


def _capture_actions() -> dict:
    import argparse

    from app.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return {a.option_strings[-1]: a for a in sub.choices["capture"]._actions if a.option_strings}


def readme_default_drift(readme: str) -> list[str]:
    """The README's 'Useful capture options' against capture's parser: each option there that takes
    a value (not a switch, nor the camera) says `default X` (an on|off one: or `X by default`), and X is the code's
    (the words after 'default' up to ';', ':' or ')'; the defaults that depend on the scene or the
    driver in the words of app/settings.py, app/scene.py and capture's help)."""
    import argparse
    import dataclasses

    from app import settings as S
    from app.scene import Sky

    para = readme[readme.index("Useful `capture` options"):readme.index("`--buffers DIR` writes")]
    actions = _capture_actions()
    dome = next(f.default for f in dataclasses.fields(Sky) if f.name == "dome_lights")
    by_words = {"--width": f"{actions['--width'].default}x{actions['--height'].default}",
                "--vpl-eps": f"{actions['--vpl-eps'].default:g} m",
                "--dome-lights": f"the scene's [sky] dome_lights, else {dome}",
                "--ao-radius": f"the scene's [ao] radius, else {S.DEFAULT_AO_RADIUS:g} m"}
    for flag in ("--exposure", "--gather-points"):  # the driver's or the frame's: as the help says
        by_words[flag] = re.search(r"default: ([^;:)]+)", actions[flag].help).group(1)
    out = []
    for m in re.finditer(r"`(--[a-z-]+)[^`]*`([^`]*)", para):
        flag, after = m.group(1), m.group(2)
        a = actions.get(flag)
        if a is None or isinstance(a, argparse._StoreTrueAction) or flag.startswith(("--camera-", "--fov")):
            continue
        stated = re.match(r"\s*\((?:[^();:]*, )?default:? ([^;:)]+)", after)
        if a.choices in (("on", "off"),) and stated is None:  # a switch may say "off by default" too
            stated = re.search(r"\b(on|off) by default", after)
        want = by_words.get(flag, f"{a.default:g}" if isinstance(a.default, float) else str(a.default))
        if stated is None:
            out.append(f"{flag}: no default stated (the code's: {want})")
        elif " ".join(stated.group(1).split()) != want:
            out.append(f"{flag}: README says default {' '.join(stated.group(1).split())!r}, the code {want!r}")
    return out


def test_the_readme_states_capture_defaults_as_the_code_has_them():
    """Each value option of the README's 'Useful capture options' states its default, the code's
    (only --rsm-size's was stated; the tile, VPL count, shadow size, tone map, exposure, obscurance
    radius and the rest were not; four of the five on|off switches said none)."""
    assert readme_default_drift((ROOT / "README.md").read_text()) == []


# Numbers a page quotes from the page that measured them: (what, quoting page, its pattern, the
# measuring page, its pattern), each pattern with one group, the number; the quote rounds it.
QUOTED = [
    ("block gather speed-up, T = 8, 256 VPLs", "README.md", r"indirect gather ([\d.]+)x faster at T = 8",
     "docs/block_shading.md", r"\n\| 8 \| [\d.]+ \| [\d.]+ \| ([\d.]+)x \|"),
    ("block gather speed-up, T = 8, 1024 VPLs", "README.md", r"at T = 8 with\s+256 VPLs, ([\d.]+)x with 1024",
     "docs/block_shading.md", r"T = 4 / 8 / 16: [\d.]+x / \*\*([\d.]+)x\*\*"),
    ("whole-frame FPS on building", "README.md", r"([\d.]+) FPS median on `building`", "docs/benchmarks.md",
     r"([\d.]+) FPS median\*\*"),
    ("viewer FPS on cornell", "README.md", r"([\d.]+) FPS on `cornell`", "docs/viewer.md", r"\| `cornell` \| ([\d.]+) \|"),
    ("viewer FPS on building", "README.md", r"([\d.]+) FPS on `building`", "docs/viewer.md", r"\| `building` \| ([\d.]+) \|"),
    ("building at render scale 0.5", "README.md", r"`building` [\d.]+ -> ([\d.]+) FPS", "docs/viewer.md",
     r"`building` [\d.]+ -> \*\*([\d.]+) FPS"),
    ("one sample, FLIP", "README.md", r"FLIP ([\d.]+) with one sample", "docs/validation.md", r"\n\| 1 \| [\d.]+, [\d.]+, ([\d.]+)"),
    ("batched per-pixel gather, ms", "docs/architecture.md", r"gather went from ~[\d.]+ to ~([\d.]+) ms",
     "docs/benchmarks.md", r"\| VPL gather / block pass, mean wall \(ms\) \| [\d.]+ \| ([\d.]+) \|"),
    ("batched per-pixel gather, ms", "docs/benchmarks.md", r"per-pixel gather from ~[\d.]+ to ~([\d.]+) ms",
     "docs/benchmarks.md", r"\| VPL gather / block pass, mean wall \(ms\) \| [\d.]+ \| ([\d.]+) \|"),
    ("averaging 17 samples, FLIP", "README.md", r"([\d.]+) with 17:", "docs/validation.md", r"\n\| 17 \| [\d.]+, [\d.]+, ([\d.]+)"),
]


def quoted_number_drift(pages: dict[str, str]) -> list[str]:
    out = []
    for what, quoting, mine, page, theirs in QUOTED:
        a, b = re.search(mine, pages[quoting]), re.search(theirs, pages[page])
        if a is None or b is None:
            out.append(f"{what}: {quoting if a is None else page} no longer says it")
            continue
        digits = len(a.group(1).partition(".")[2])
        if float(a.group(1)) != round(float(b.group(1)), digits):
            out.append(f"{what}: {quoting} {a.group(1)}, {page} {b.group(1)}")
    return out


def test_numbers_the_readme_quotes_are_their_pages():
    """A figure a page quotes is the one on the page that measured it (the README gave the block
    gather 1.7x at T = 8, an older run's, where docs/block_shading.md's table says 2.1x;
    docs/architecture.md the batched per-pixel gather ~160 -> ~43 ms and docs/benchmarks.md ~170 -> ~42
    ms, for the 171.5 -> 42.7 ms of its table: the ~43 is held)."""
    pages = {page: (ROOT / page).read_text() for q in QUOTED for page in (q[1], q[3])}
    assert quoted_number_drift(pages) == []


def test_the_readme_table_gives_every_flag_of_reference_compare_and_info():
    """The commands table's row of `reference`, `compare` and `info` names each flag of the command
    (the camera's aside: the README's capture options name them for reference too); reference's
    --width, --height and --dome-lights were in its --help alone."""
    opts = _subcommand_options()
    readme = (ROOT / "README.md").read_text()
    missing = []
    for sub in ("reference", "compare", "info"):
        row = re.search(rf"^\| `radiance {sub} .*$", readme, re.M).group(0)
        missing += [f"{sub} {f}" for f in sorted(opts[sub] - {"--help"})
                    if not f.startswith(("--camera-", "--fov")) and not _named(f, row)]
    assert missing == []


def test_the_readme_table_names_what_each_flag_takes_as_the_help_does():
    """The commands table's rows of a frame's capture, bench, reference, compare and info write what
    a flag takes as --help shows it (compare's row said `--out flip.png --json F`, reference's
    `--out ref.exr`, info's `--json F` where compare's and bench's --help say F.json, bench's
    `--compare A.json B.json` where its --help says OLD.json NEW.json)."""
    import argparse

    from app.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    readme = (ROOT / "README.md").read_text()
    differ = []
    for name in ("capture", "bench", "reference", "compare", "info"):
        row = re.search(rf"^\| `radiance {name} [^|]*", readme, re.M).group(0)  # (capture: its first row, one frame)
        actions = {a.option_strings[-1]: a for a in sub.choices[name]._actions if a.option_strings}
        for flag, takes in re.findall(r"(--[a-z-]+)((?: [A-Za-z][^\s\]`|]*)+)", row):
            a = actions.get(flag)
            if a is None or a.metavar is None:
                continue
            want = [a.metavar] if isinstance(a.metavar, str) else list(a.metavar)
            if takes.split()[:len(want)] != want:
                differ.append(f"{name} {flag}: README {takes.strip()}, --help {' '.join(want)}")
    assert differ == []


def test_documented_commands_take_their_flags():
    """Every `radiance SUB ...` command in the README and docs/ (in backticks or an indented
    block, continued lines included) uses only flags SUB has, and bench's --sweep only its keys."""
    from app.bench import SWEEP_KEYS

    opts = _subcommand_options()
    bad = []
    for page in _pages():
        text = page.read_text()
        spans = re.findall(r"`(radiance [a-z]+\b[^`]*)`", text)
        spans += re.findall(r"^ {4}(radiance [a-z]+(?:[^\n]*\\\n)*[^\n]*)", text, re.M)
        for cmd in spans:
            sub = cmd.split()[1]
            if sub not in opts:
                continue
            for flag in re.findall(r"(?<![\w-])--[a-z][a-z0-9-]*", cmd.split("#")[0]):
                if flag not in opts[sub]:
                    bad.append(f"{page.relative_to(ROOT)}: {sub} has no {flag}: {' '.join(cmd.split())[:100]}")
            for key in re.findall(r"--sweep\s+([a-z-]+)=", cmd):
                if key not in SWEEP_KEYS:
                    bad.append(f"{page.relative_to(ROOT)}: bench has no --sweep key {key}")
    assert bad == []


def test_documented_scripts_take_their_flags():
    """Every `python3 bench/X.py ...` (or docs/, tools/) command in the README and docs/ names a
    script that is there, and each of its flags is one the script defines (as a string in it)."""
    bad = []
    for page in _pages():
        text = page.read_text()
        spans = re.findall(r"`python3 ((?:bench|docs|tools)/[\w/]+\.py)([^`]*)`", text)
        spans += re.findall(r"^ {4}python3 ((?:bench|docs|tools)/[\w/]+\.py)((?:[^\n]*\\\n)*[^\n]*)", text, re.M)
        for script, args in spans:
            if not (ROOT / script).is_file():
                bad.append(f"{page.relative_to(ROOT)}: no {script}")
                continue
            source = (ROOT / script).read_text()
            for flag in re.findall(r"(?<![\w-])--[a-z][a-z0-9-]*", args.split("#")[0]):
                if f'"{flag}"' not in source and f"'{flag}'" not in source:
                    bad.append(f"{page.relative_to(ROOT)}: {script} has no {flag}")
    assert bad == []


def unnamed_mesh_formats(text: str) -> list[str]:
    from app.scene import MESH_SUFFIXES

    names = {".gltf": "glTF"}
    return [s for s in MESH_SUFFIXES if names.get(s, s[1:].upper()) not in text]


def test_every_mesh_format_the_loader_takes_is_named():
    """The README and capture's help name every suffix a bare mesh scene may have (STL and OFF
    load, and were named nowhere but the viewer's page)."""
    from app.cli import build_parser

    assert unnamed_mesh_formats((ROOT / "README.md").read_text()) == []
    assert unnamed_mesh_formats(build_parser()._subparsers._group_actions[0].choices["capture"].format_help()) == []


def test_the_readme_names_every_built_in_scene():
    """SCENE's built-in names in the README are the loader's (scenes/*.toml)."""
    from app.scene import builtin_scenes

    text = (ROOT / "README.md").read_text()
    sentence = re.search(r"`SCENE` is a built-in name \(([^)]*)\)", text).group(1)
    assert sorted(re.findall(r"`([a-z_]+)`", sentence)) == sorted(builtin_scenes())


def broken_links(page, text: str) -> list[str]:
    out = []
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        path = target.split("#")[0]
        if path and not re.match(r"[a-z]+:", path) and not (page.parent / path).exists():
            out.append(f"{page.relative_to(ROOT)}: {target}")
    return out


def test_markdown_links_and_images_resolve():
    """Every relative `](path)` of the README and docs/ (links and images) names a file that is there."""
    assert [b for page in _pages() for b in broken_links(page, page.read_text())] == []


SCENE_TABLES = {"camera": "CAMERA_KEYS", "mesh": "MESH_KEYS", "sun": "SUN_KEYS", "sky": "SKY_KEYS",
                "spot": "SPOT_KEYS", "point": "POINT_KEYS", "ao": "AO_KEYS", "bench": "BENCH_KEYS",
                "bench.keyframe": "KEYFRAME_KEYS"}


def scene_key_drift(page: str) -> list[str]:
    """The example scene file of docs/architecture.md against the loader's keys: each key it sets
    (in the TOML or in a comment's 'key = ...') is one its table takes, and each key a table takes
    is set so in that table's lines."""
    import app.scene as S

    block = re.search(r"```toml\n(.*?)```", page, re.S).group(1)
    sections: dict[str, list[str]] = {"": []}
    table = ""
    for line in block.splitlines():
        m = re.match(r"\s*\[\[?([a-z.]+)\]\]?", line)
        if m:
            table = m.group(1)
            sections.setdefault(table, [])
            if "." in table:  # [[bench.keyframe]] names bench's keyframe
                sections.setdefault(table.rsplit(".", 1)[0], []).append(table.rsplit(".", 1)[1] + " = [...]")
        sections[table].append(line)
    out = []
    for table, lines in sections.items():
        accepted = S.TOP_KEYS if table == "" else getattr(S, SCENE_TABLES[table]) if table in SCENE_TABLES else None
        if accepted is None:
            out.append(f"[{table}]: not a table of the loader")
            continue
        body = "\n".join(re.sub(r"^\s*\[\[?[a-z.]+\]\]?", "", ln) for ln in lines)
        assigned = set(re.findall(r"(?<![\w.\"])([a-z_]+)\s*=(?!=)", body))
        for key in sorted(assigned - set(accepted)):
            out.append(f"[{table}] {key}: documented, not taken by the loader")
        if table:
            for key in sorted(accepted - assigned):
                out.append(f"[{table}] {key}: taken by the loader, not documented")
    return out


def test_scene_file_keys_in_architecture_are_the_loaders():
    """docs/architecture.md's scene file names every key app/scene.py takes and none it refuses
    ([[mesh]] name, the lights' photometric keys and their colour were missing)."""
    assert scene_key_drift((ROOT / "docs" / "architecture.md").read_text()) == []


def test_scripts_help_says_a_whole_first_paragraph():
    """A script's --help opens with its docstring's first paragraph whole (bench/feature_costs.py,
    bench/refine_cost.py and docs/make_scenes.py took its first line, which stopped mid-sentence:
    "(the numbers in docs/viewer.md,"; bench/block_vs_pixel.py, fireflies.py, indirect_costs.py,
    obscurance_images.py, stages.py and uniform_loads.py gave none: their --help was the flags alone)."""
    import ast

    cut = []
    for script in sorted([*ROOT.glob("bench/*.py"), *ROOT.glob("docs/*.py"), *ROOT.glob("tools/*.py")]):
        source = script.read_text()
        if "ArgumentParser(" in source and "ArgumentParser(description=" not in source:
            cut.append(f"{script.relative_to(ROOT)}: no description")  # (its --help said nothing of what it does)
        if "ArgumentParser(description=__doc__" not in source:
            continue
        call = re.search(r"ArgumentParser\(description=(__doc__\.\w+\([^)]*\)\[0\])\)", source).group(1)
        doc = ast.get_docstring(ast.parse(source), clean=False)
        said = " ".join(eval(call, {"__doc__": doc}).split())  # the expression the script gives argparse
        if not said.endswith((".", ":", ")")):
            cut.append(f"{script.relative_to(ROOT)}: {said[-60:]!r}")
    assert cut == []


def test_targets_run_time_is_the_last_runs():
    """docs/benchmarks.md and bench/targets.py's docstring give the run time of bench/targets.py's
    last run, the one docs/targets.md records (the page said 2.5-10 minutes, then '1 min 46 s to
    1 min 53 s in the runs docs/targets.md recorded', though the run at 9bac021 took 2.5; the
    script's docstring still said 2.5 minutes)."""
    last = re.search(r"`[0-9a-f]{7}`, (\d+ min \d+ s)\)", (ROOT / "docs" / "targets.md").read_text()).group(1)
    said = {}
    for page in ("docs/benchmarks.md", "bench/targets.py"):
        m = re.search(r"its last (?:calm )?run took (\d+ min \d+ s)", " ".join((ROOT / page).read_text().split()))
        said[page] = m and m.group(1)
    assert said == {page: last for page in said}


def _script_parsers():
    """(script, its argparse parser) for every script under bench/, docs/ and tools/: each run as
    __main__ until it asks its parser for the arguments."""
    import argparse
    import runpy
    import sys

    class Parsed(Exception):
        pass

    def grab(self, *args, **kwargs):
        raise Parsed(self)

    out = []
    scripts = sorted([*ROOT.glob("bench/*.py"), *ROOT.glob("docs/*.py"), *ROOT.glob("tools/*.py")])
    real_parse, real_argv, real_path = argparse.ArgumentParser.parse_args, sys.argv, list(sys.path)
    argparse.ArgumentParser.parse_args = grab
    try:
        for script in scripts:
            if "ArgumentParser(" not in script.read_text():
                continue
            sys.argv = [str(script)]
            try:
                runpy.run_path(str(script), run_name="__main__")
            except Parsed as got:
                out.append((script.relative_to(ROOT), got.args[0]))
    finally:
        argparse.ArgumentParser.parse_args, sys.argv, sys.path[:] = real_parse, real_argv, real_path
    return out


def test_scripts_help_describes_every_option():
    """Every option of a script's --help says what it takes (a placeholder such as N, PX, DIR,
    not argparse's WIDTH / REPEAT / IMAGES) and what it does, and an option with a default says
    the default (bench/block_vs_pixel.py --help gave `--width WIDTH`, `--json JSON`, nothing
    more; bench/fireflies.py's `--shading SHADING` named neither its choices nor its default)."""
    import argparse

    parsers = _script_parsers()
    assert len(parsers) >= 15, [str(s) for s, _ in parsers]
    lacking = []
    for script, parser in parsers:
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            flag = action.option_strings[0] if action.option_strings else action.dest
            text = (action.help or "") % {"default": action.default}
            if not text.strip():
                lacking.append(f"{script} {flag}: no help")
            takes = action.nargs != 0
            if action.option_strings and takes and action.metavar is None and action.choices is None:
                lacking.append(f"{script} {flag}: no placeholder")
            given = action.default not in (None, False, [], "", argparse.SUPPRESS)
            if takes and given and not action.required and "default" not in text:
                lacking.append(f"{script} {flag}: default {action.default!r} not said")
    assert lacking == []


def test_the_light_plans_costs_name_the_command_that_measured_them():
    """docs/architecture.md's planning cost (108 lights' 216 slots, 256 dome lights and 300 spots,
    and planned apart) and docs/targets.md's bookkeeping of the plan in the shadow pass stated
    numbers without a command; bench/light_plan.py measures them, named beside them, and runs."""
    arch = " ".join((ROOT / "docs" / "architecture.md").read_text().split())
    targets = " ".join((ROOT / "docs" / "targets.md").read_text().split())
    assert re.search(r"`python3 bench/light_plan\.py` \([^)]*\) gave [\d.]+ ms of CPU a frame for those 108 lights", arch)
    assert "PYTHONPATH=old python3 bench/light_plan.py`), " in arch
    assert re.search(r"bookkeeping is timed there \([\d.]+ ms a frame [^)]*`python3 bench/light_plan\.py --scene building`\)",
                     targets)
    r = subprocess.run([sys.executable, "bench/light_plan.py", "--frames", "3", "--rounds", "1"], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.count("\n") == 4 and "| 108 spots, 216 slots | " in r.stdout, r
