"""bench/targets.py: each claim read from its report, measured against its target."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

spec = importlib.util.spec_from_file_location("targets", Path(__file__).resolve().parent.parent / "bench" / "targets.py")
targets = importlib.util.module_from_spec(spec)
spec.loader.exec_module(targets)


def _run(scene, sweep, settings, passes, median, frames=4):
    """A bench run with what the summary reads: per-frame pass times, the frame's median."""
    return {"scene": scene, "sweep": sweep, "settings": {"vpls": 256, "rsm_cache": True, **settings},
            "sun_spin_deg_per_s": 0.0, "frames": frames, "frame_ms": [median] * frames, "stats": {"median": median},
            "pass_ms": {k: [v] * frames for k, v in passes.items()},
            "pass_call_ms": {k: [0.0] * frames for k in passes}}


def _reports(gather_speedup=8.5, drop_to=5, pool=(60.0, 0.5), frames=(300.0, 90.0), direct=(200.0, 50.0)):
    gather = {"rows": [{"tile": t, "speedup": gather_speedup, "pixel_ms": 40.0, "block_ms": 40.0 / gather_speedup,
                        "edge_pixel_fraction": 0.05, "per_pixel_fraction": 0.06, "relative_rmse": 0.04,
                        "edge_max_rel_err": 0.0} for t in (4, 8, 16)]}
    fire = {"scenes": {"cave": {"no_ao": {"visible": 30, "mean": 1.0}, "ao": {"visible": drop_to, "mean": 0.9}}}}
    tables = {"runs": [_run("cave", {"rsm-cache": False}, {"rsm_cache": False}, {"rsm": pool[0], "vpl": 0.0}, 100),
                       _run("cave", {"rsm-cache": True}, {"rsm_cache": True}, {"rsm": pool[1], "vpl": 0.0}, 50)]}
    shading = {"runs": [_run("building", {"shading": "pixel"}, {}, {"obscurance": 25.0}, frames[0]),
                        _run("building", {"shading": "block"}, {}, {"obscurance": 25.0}, frames[1])]}
    culling = {"runs": [_run("spotlights", {"light-culling": False}, {}, {"direct": direct[0], "light_cull": 0.0}, 300),
                        _run("spotlights", {"light-culling": True}, {}, {"direct": direct[1], "light_cull": 5.0}, 100)]}
    return dict(gather=gather, fireflies=fire, tables=tables, shading=shading, culling=culling)


def _met(rows):
    return {r["claim"]: r["met"] for r in rows if r["target"] != "report"}


def test_every_claim_met():
    met = _met(targets.summarise(**_reports()))
    assert len(met) == 8 and all(met.values()), met


@pytest.mark.parametrize("change, claim", [
    (dict(gather_speedup=7.9), "indirect gather, pixel / block at T = 8"),
    (dict(drop_to=7), "cave: fireflies, obscurance on vs off"),  # 77% fewer
    (dict(pool=(60.0, 6.1)), "cave, 256 VPLs: RSM + VPL per frame, per-frame / pool"),
    (dict(frames=(300.0, 101.0)), "building: frame, pixel / block shading (median)"),
    (dict(direct=(200.0, 70.0)), "spotlights: direct pass, loop / tiled culling"),
])
def test_a_claim_short_of_its_target_is_not_met(change, claim):
    met = _met(targets.summarise(**_reports(**change)))
    assert not met.pop(claim) and all(met.values()), met


def test_the_table_names_the_misses():
    rows = targets.summarise(**_reports(frames=(300.0, 150.0)))
    text = targets.markdown(rows, "head")
    assert "2.00x (300.0 / 150.0 ms) | >= 3x | **no** |" in text
    assert "FPS" in text and text.count("| yes |") == 7


@pytest.mark.parametrize("before, after, met", [(0, 0, True), (0, 3, False), (10, 2, True), (10, 3, False)])
def test_fireflies_with_none_to_remove(before, after, met):
    reports = _reports()
    reports["fireflies"]["scenes"]["cave"]["no_ao"]["visible"] = before
    reports["fireflies"]["scenes"]["cave"]["ao"]["visible"] = after
    assert _met(targets.summarise(**reports))["cave: fireflies, obscurance on vs off"] is met


def test_the_frame_ratio_is_the_median_rounds():
    """Rounds of the pixel / block sweep: the median round's ratio, FPS and obscurance time, every round shown."""
    reports = _reports()
    one = lambda frames, ao: {"runs": [_run("building", {"shading": "pixel"}, {}, {"obscurance": ao}, frames[0]),
                                       _run("building", {"shading": "block"}, {}, {"obscurance": ao}, frames[1])]}
    reports["shading"] = [one((300.0, 100.0), 20.0), one((300.0, 200.0), 40.0), one((300.0, 80.0), 10.0)]
    rows = {r["claim"]: r for r in targets.summarise(**reports)}
    frame = rows["building: frame, pixel / block shading (median)"]
    assert frame["value"] == 3.0 and frame["met"]
    assert frame["measured"] == "3.00x (300.0 / 100.0 ms; rounds: 3.00x, 1.50x, 3.75x)"
    assert rows["building, block shading, obscurance on: median FPS"]["value"] == 10.0
    assert rows["building: obscurance + blur, mean"]["value"] == 20.0



def test_a_rounds_report_gives_the_rounds_commands_numbers():
    """`radiance bench --rounds 3` (one report, each run's frames round after round) reads as the
    three reports of three commands did."""
    one = lambda frames, ao: {"runs": [_run("building", {"shading": "pixel"}, {}, {"obscurance": ao}, frames[0]),
                                       _run("building", {"shading": "block"}, {}, {"obscurance": ao}, frames[1])]}
    rounds = [one((300.0, 100.0), 20.0), one((300.0, 200.0), 40.0), one((300.0, 80.0), 10.0)]
    merged = {"rounds": {"count": 3}, "runs": []}
    for i, run in enumerate(rounds[0]["runs"]):
        per = [r["runs"][i] for r in rounds]
        merged["runs"].append({**run, "frame_ms": [x for r in per for x in r["frame_ms"]],
                               "stats": {"median": float(sorted(x for r in per for x in r["frame_ms"])[6])},
                               "pass_ms": {k: [x for r in per for x in r["pass_ms"][k]] for k in run["pass_ms"]},
                               "pass_call_ms": {k: [x for r in per for x in r["pass_call_ms"][k]] for k in run["pass_ms"]},
                               "rounds": {"count": 3, "medians": [r["stats"]["median"] for r in per]}})
    reports = _reports()
    by_commands = targets.summarise(**{**reports, "shading": rounds})
    by_rounds = targets.summarise(**{**reports, "shading": merged})
    assert by_rounds == by_commands
    frame = {r["claim"]: r for r in by_rounds}["building: frame, pixel / block shading (median)"]
    assert frame["measured"] == "3.00x (300.0 / 100.0 ms; rounds: 3.00x, 1.50x, 3.75x)"


def test_a_scene_name_with_a_pipe_stays_in_its_cell():
    """A report's scene named `a|b` (its file `a|b.toml`) is in the claims: escaped, each row of
    the table keeps the header's five cells."""
    import re

    reports = _reports()
    for run in reports["tables"]["runs"]:
        run["scene"] = "a|b"
    text = targets.markdown(targets.summarise(**reports), "head")
    rows = [ln for ln in text.splitlines() if ln.startswith("|")]
    assert {len(re.findall(r"(?<!\\)\|", ln)) for ln in rows} == {6} and "a\\|b, 256 VPLs" in text


@pytest.mark.parametrize("change, key, value, claim, text, met", [
    ({}, "relative_rmse", 0.049989, "block vs pixel indirect irradiance at T = 8, relative RMSE", "4.999%", True),
    (dict(gather_speedup=7.96), None, None, "indirect gather, pixel / block at T = 8", "7.96x (", False),
])
def test_a_value_near_its_bound_is_not_shown_as_the_bound(change, key, value, claim, text, met):
    """A value that rounds to its target's bound is shown with the digits that tell it from the
    bound: a relative RMSE of 4.999% read "5.00%" beside "< 5%", met; 7.96x read "8.0x", not met."""
    reports = _reports(**change)
    if key:
        for r in reports["gather"]["rows"]:
            r[key] = value
    row = {r["claim"]: r for r in targets.summarise(**reports)}[claim]
    assert row["measured"].startswith(text) and row["met"] is met, row
    assert targets.beside(0.0412, 0.05, ".2%") == "4.12%" and targets.beside(-0.1499, 0.15, "+.1%") == "-14.99%"


def test_a_round_near_the_bound_reads_as_the_median_round_does():
    """The shading row's rounds were each at 2 digits: the median round's 2.996x, said 2.996x
    beside ">= 3x", read 3.00x again in the rounds' list."""
    rounds = [_reports(frames=(ms, 100.0))["shading"] for ms in (299.6, 310.0, 290.0)]
    row = {r["claim"]: r for r in targets.summarise(**{**_reports(), "shading": rounds})}[
        "building: frame, pixel / block shading (median)"]
    assert row["measured"].startswith("2.996x (") and "rounds: 2.996x, 3.10x, 2.90x)" in row["measured"], row
    assert row["met"] is False
