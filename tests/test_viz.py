"""Seeing an episode: the rerun recording (read back with rerun's own reader), the PNG plot, and sumo-gui
(under a virtual display where Xvfb exists). Bad input: one line, exit status 2, nothing written."""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import time
from collections import defaultdict
from pathlib import Path

import matplotlib.image
import numpy as np
import pandas as pd
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from sumo_ipl import cosim

from sumo_ipl.cosim import trace_file
from sumo_ipl.views import gui, plot, rerun_recording as viz
from sumo_ipl.cli import main
from sumo_ipl.errors import InputError
from sumo_ipl.humans import make_human
from sumo_ipl.planners import make_planner
from sumo_ipl.planners.base import Decision, Planner
from sumo_ipl.world.state import RobotAction

from conftest import NETWORKS

LANE_SWITCH = str(NETWORKS / "lane_switch.net.xml")


class BeliefPlanner(Planner):
    """Reports what an IPL planner reports (belief, bonus, p_G): heuristic actions, a made-up belief."""

    name = "belief-test"

    def reset(self, scenario, rng):
        super().reset(scenario, rng)
        self.inner = make_planner("heuristic")
        self.inner.reset(scenario, rng)

    def plan(self, obs):
        chosen = self.inner.plan(obs)
        p = 1.0 / (1.0 + math.exp(-(obs.decision - 3)))  # rises from 0.05 to ~1 over the episode
        return Decision(chosen.action, {"belief_conservative": p, "bonus": 0.1 * obs.decision, "p_G": 0.9})


@pytest.fixture(scope="module")
def episode(scenarios):
    """A lane-switch episode whose planner reports a belief."""
    return cosim.run_episode(scenarios["lane_switch"], BeliefPlanner(), make_human("sumo"), seed=1)


@pytest.fixture(scope="module")
def plain_episode(scenarios):
    """A lane-switch episode of the heuristic planner (no belief columns)."""
    return cosim.run_episode(scenarios["lane_switch"], make_planner("heuristic"), make_human("sumo"), seed=1)


def _rrd(path: Path) -> tuple[dict[str, int], dict[str, list[pa.RecordBatch]], int]:
    """Read a .rrd with rerun's own reader: static entities -> chunks, temporal entities -> batches,
    and the number of blueprints stored with it."""
    reader = RrdReader(path)
    static: dict[str, int] = defaultdict(int)
    temporal: dict[str, list[pa.RecordBatch]] = defaultdict(list)
    for chunk in reader.stream():
        if chunk.is_static:
            static[chunk.entity_path] += 1
        else:
            assert chunk.timeline_names == [viz.TIMELINE]
            temporal[chunk.entity_path].append(chunk.to_record_batch())
    return static, temporal, len(reader.blueprints())


def _times_s(batches: list[pa.RecordBatch]) -> list[float]:
    return sorted(t / 1e9 for b in batches for t in b.column(viz.TIMELINE).cast(pa.int64()).to_pylist())


def _column(batches: list[pa.RecordBatch], name: str) -> list:
    return [x for b in batches for x in b.column(name).to_pylist()]


# --- rerun ---------------------------------------------------------------------------------------

def test_rerun_recording_reads_back_with_entities_and_one_frame_per_step(episode, scenarios, tmp_path):
    path = viz.write_rrd(episode.trace, scenarios["lane_switch"], tmp_path / "ep.rrd")
    static, temporal, blueprints = _rrd(path)
    assert blueprints == 1  # the default layout travels with the file
    for entity in ("/world", "/world/lanes", "/world/conflict"):
        assert entity in static and entity not in temporal  # logged once
    tr = episode.trace
    for car in ("/world/ego", "/world/human"):
        assert _times_s(temporal[car]) == pytest.approx(tr["time_s"].tolist())  # one frame per SUMO step
    for series in ("speed/ego", "speed/human", "distance/d_H", "distance/d_R", "tmtc/near_miss", "accel/a_R",
                   "belief/conservative", "belief/p_G", "bonus", "plan_time", "action"):
        assert f"/plots/{series}" in temporal, series
    decisions = tr["plan_time_s"].notna()
    assert _times_s(temporal["/plots/belief/conservative"]) == pytest.approx(tr.loc[decisions, "time_s"].tolist())
    values = [v[0] for v in _column(temporal["/plots/belief/conservative"], "Scalars:scalars")]
    assert values == pytest.approx(tr.loc[decisions, "belief_conservative"].tolist(), rel=1e-6)
    assert _column(temporal["/plots/tmtc/near_miss"], "Scalars:scalars") == [[1.0], [1.0]]


def _blueprint_views(path: Path) -> set[tuple[str, str]]:
    """(view class, origin) of every view in the recording's stored blueprint."""
    reader = RrdReader(path)
    views = set()
    for chunk in reader.stream(store=reader.blueprints()[0]):
        batch = chunk.to_record_batch()
        if "ViewBlueprint:class_identifier" in batch.schema.names:
            views.add((batch.column("ViewBlueprint:class_identifier").to_pylist()[0][0],
                       batch.column("ViewBlueprint:space_origin").to_pylist()[0][0]))
    return views


def test_rerun_blueprint_shows_the_map_and_the_series(episode, plain_episode, scenarios, tmp_path):
    with_belief = viz.write_rrd(episode.trace, scenarios["lane_switch"], tmp_path / "a.rrd")
    views = _blueprint_views(with_belief)
    assert {("3D", "world"), ("StateTimeline", "plots/action"), ("TimeSeries", "plots/speed"),
            ("TimeSeries", "plots/distance"), ("TimeSeries", "plots/tmtc"), ("TimeSeries", "plots/belief"),
            ("TimeSeries", "plots/bonus"), ("TimeSeries", "plots/plan_time")} <= views
    without = _blueprint_views(viz.write_rrd(plain_episode.trace, scenarios["lane_switch"], tmp_path / "b.rrd"))
    assert ("TimeSeries", "plots/belief") not in without and ("3D", "world") in without


def test_rerun_own_cli_verifies_the_recording(plain_episode, scenarios, tmp_path):
    exe = viz.viewer_executable() or shutil.which("rerun")
    assert exe is not None, "rerun-sdk, a dependency, installs the rerun CLI; it is missing"
    path = viz.write_rrd(plain_episode.trace, scenarios["lane_switch"], tmp_path / "ep.rrd")
    res = subprocess.run([exe, "rrd", "verify", str(path)], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert "1 file verified without error" in res.stdout + res.stderr


def test_rerun_boxes_sit_behind_the_front_bumper_turned_to_the_heading(episode, scenarios, tmp_path):
    path = viz.write_rrd(episode.trace, scenarios["lane_switch"], tmp_path / "ep.rrd")
    _, temporal, _ = _rrd(path)
    ego = temporal["/world/ego"]
    centres = [c[0] for c in _column(ego, "Boxes3D:centers")]
    turns = [r[0]["angle"] for r in _column(ego, "Boxes3D:rotation_axis_angles")]
    labels = [s[0] for s in _column(ego, "Boxes3D:labels")]
    tr = episode.trace
    rad = np.radians(tr["ego_angle_deg"].to_numpy())
    assert [c[0] for c in centres] == pytest.approx(tr["ego_x_m"] - 2.5 * np.sin(rad), abs=1e-4)
    assert [c[1] for c in centres] == pytest.approx(tr["ego_y_m"] - 2.5 * np.cos(rad), abs=1e-4)
    assert turns == pytest.approx(np.radians(90.0 - tr["ego_angle_deg"]), abs=1e-5)  # stored in radians
    assert labels[0] == f"ego: {tr['action_R'].iloc[0]}"
    human_labels = [s[0] for s in _column(temporal["/world/human"], "Boxes3D:labels")]
    assert set(human_labels) == {f"human ({episode.intention})"}
    colours = [c[0] for c in _column(temporal["/world/human"], "Boxes3D:colors")]  # packed 0xRRGGBBAA
    belief = tr["belief_conservative"].ffill()
    assert colours == [int.from_bytes(bytes(gui.belief_rgba(p)), "big") for p in belief]


@pytest.mark.parametrize("front, angle, centre, turn", [
    ((10.0, 0.0), 90.0, (7.5, 0.0), 0.0),     # heading east: the box along +x, behind the bumper
    ((10.0, 0.0), 0.0, (10.0, -2.5), 90.0),   # north
    ((0.0, 0.0), 180.0, (0.0, 2.5), -90.0),   # south
    ((0.0, 0.0), 270.0, (2.5, 0.0), -180.0),  # west
])
def test_box_pose_hand_worked(front, angle, centre, turn):
    (cx, cy), deg = viz.box_pose(*front, angle, length_m=5.0)
    assert (cx, cy) == pytest.approx(centre, abs=1e-12)
    assert deg == pytest.approx(turn)


def test_rerun_without_planner_columns_has_no_belief_series(plain_episode, scenarios, tmp_path):
    path = viz.write_rrd(plain_episode.trace, scenarios["lane_switch"], tmp_path / "ep.rrd")
    _, temporal, _ = _rrd(path)
    assert not any(e.startswith(("/plots/belief", "/plots/bonus")) for e in temporal)
    assert "/plots/plan_time" in temporal


def test_cli_run_writes_the_recording(tmp_path, capsys):
    out = tmp_path / "ep.rrd"
    assert main(["run", LANE_SWITCH, "--seed", "1", "--rerun", str(out)]) == 0
    assert f"rerun      {out}" in capsys.readouterr().out
    _, temporal, _ = _rrd(out)
    assert "/world/ego" in temporal
    assert [p.name for p in tmp_path.iterdir()] == ["ep.rrd"]  # no temporary file left


@pytest.mark.parametrize("extra, message", [
    (["--rerun", "{tmp}/ep.txt"], "must end in .rrd"),
    (["--rerun", "{tmp}/no/dir/ep.rrd"], "does not exist; create it first"),
    (["--rerun-spawn"], "the rerun viewer needs a display"),
    (["--gui"], "sumo-gui needs a display and no DISPLAY is set; run under xvfb-run or drop --gui"),
    (["--gui-delay", "5"], "--gui-delay only applies with --gui"),
])
def test_cli_run_bad_viz_options_fail_fast_in_one_line(tmp_path, capsys, monkeypatch, extra, message):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    t0 = time.perf_counter()
    assert main(["run", LANE_SWITCH, "--trace", str(tmp_path / "t.parquet"),
                 *(a.format(tmp=tmp_path) for a in extra)]) == 2
    assert time.perf_counter() - t0 < 5.0  # checked before SUMO starts, no minute of TraCI retries
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1 and message in captured.err
    assert list(tmp_path.iterdir()) == []


def test_write_rrd_on_a_bad_trace_leaves_nothing(tmp_path):
    with pytest.raises(InputError, match="the trace lacks column"):
        viz.write_rrd(pd.DataFrame({"time_s": [0.0]}), None, tmp_path / "x.rrd")
    assert list(tmp_path.iterdir()) == []


# --- plot ----------------------------------------------------------------------------------------

def test_plot_png_has_a_panel_for_the_belief_when_there_is_one(episode, plain_episode, tmp_path):
    with_belief = plot.write_png(episode.trace, tmp_path / "a.png")
    without = plot.write_png(plain_episode.trace, tmp_path / "b.png")
    for path in (with_belief, without):
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert matplotlib.image.imread(path).ndim == 3
    assert len(plot.figure(episode.trace).axes) == 4
    assert len(plot.figure(plain_episode.trace).axes) == 3
    assert matplotlib.image.imread(with_belief).shape[0] > matplotlib.image.imread(without).shape[0]


def test_plot_outcome_read_off_the_trace(episode):
    assert plot.outcome(episode.trace) == episode.outcome


def test_cli_plot_writes_next_to_the_trace(tmp_path, capsys, plain_episode):
    src = trace_file.save(plain_episode.trace, tmp_path / "ep.csv")
    assert main(["plot", str(src)]) == 0
    assert (tmp_path / "ep.png").read_bytes()[:4] == b"\x89PNG"
    assert main(["plot", str(src), "-o", str(tmp_path / "other.png"), "--title", "lane switch"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ep.csv", "ep.png", "other.png"]


@pytest.mark.parametrize("case, extra, message", [
    ("missing", [], "not found"),
    ("garbage", [], "could not be read"),
    ("no_cols", [], "the trace lacks column(s) step, action_R"),
    ("good", ["-o", "{tmp}/x.jpg"], "must end in .png"),
    ("good", ["-o", "{tmp}/no/dir/x.png"], "does not exist; create it first"),
])
def test_cli_plot_bad_input(tmp_path, capsys, plain_episode, case, extra, message):
    (tmp_path / "garbage.parquet").write_bytes(b"not parquet")
    (tmp_path / "no_cols.csv").write_text("time_s\n0.0\n")
    trace_file.save(plain_episode.trace, tmp_path / "good.parquet")
    files = {"missing": tmp_path / "nope.csv", "garbage": tmp_path / "garbage.parquet",
             "no_cols": tmp_path / "no_cols.csv", "good": tmp_path / "good.parquet"}
    before = sorted(tmp_path.iterdir())
    assert main(["plot", str(files[case]), *(a.format(tmp=tmp_path) for a in extra)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and "Traceback" not in err
    assert sorted(tmp_path.iterdir()) == before


# --- sumo-gui ------------------------------------------------------------------------------------

@pytest.mark.parametrize("p, rgba", [
    (0.0, (230, 0, 0, 255)), (0.5, (230, 200, 0, 255)), (1.0, (0, 200, 0, 255)),
    (None, gui.NO_BELIEF_RGBA), (float("nan"), gui.NO_BELIEF_RGBA),
])
def test_belief_colour_red_aggressive_to_green_conservative(p, rgba):
    assert gui.belief_rgba(p) == rgba


def test_every_action_has_a_colour():
    assert set(gui.ACTION_RGBA) == set(RobotAction)


@pytest.mark.parametrize("env, problem", [
    ({}, "no DISPLAY is set"),
    ({"WAYLAND_DISPLAY": "wayland-0"}, "no DISPLAY is set (sumo-gui needs X11, not Wayland)"),
    ({"DISPLAY": "garbage"}, "DISPLAY='garbage' is malformed"),
    ({"DISPLAY": ":4711"}, "no X server is listening on DISPLAY=:4711"),
])
def test_display_problems_are_named(env, problem, monkeypatch):
    monkeypatch.setattr(gui.sys, "platform", "linux")
    assert gui.display_problem(env) == problem


@pytest.fixture
def xvfb(monkeypatch):
    """A virtual X display for the test (Debian: apt-get install xvfb); skipped where there is none."""
    if not shutil.which("Xvfb"):
        pytest.skip("Xvfb is not installed (Debian/Ubuntu: apt-get install xvfb); the sumo-gui path is untested")
    read, write = os.pipe()
    proc = subprocess.Popen(["Xvfb", "-displayfd", str(write), "-screen", "0", "1280x800x24", "-nolisten", "tcp"],
                            pass_fds=(write,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write)
    with os.fdopen(read) as fh:
        number = fh.readline().strip()  # Xvfb writes its display number once it accepts clients
    if not number:
        proc.kill()
        pytest.skip("Xvfb did not start")
    monkeypatch.setenv("DISPLAY", f":{number}")
    yield f":{number}"
    proc.terminate()
    proc.wait(timeout=10)


def test_gui_episode_under_xvfb_is_coloured_and_the_same_as_headless(xvfb, scenarios, plain_episode):
    from sumo_ipl.world.sumo import Sumo

    assert gui.display_problem() is None
    sc = scenarios["lane_switch"]
    colour = gui.colour_cars(sc)
    seen = []

    def on_decision(sim, obs, decision):
        colour(sim, obs, decision)
        seen.append((sim.color(sc.human.id), gui.belief_rgba(decision.info["belief_conservative"]),
                     sim.color(sc.ego.id), gui.action_rgba(decision.action)))

    sim = Sumo(gui=True)
    try:
        ep = cosim.run_episode(sc, BeliefPlanner(), make_human("sumo"), seed=1, sim=sim,
                               on_decision=on_decision, sumo_args=gui.sumo_gui_args(delay_ms=0))
    finally:
        sim.close()
    assert seen and all(h == want_h and e == want_e for h, want_h, e, want_e in seen)
    assert len({h for h, *_ in seen}) > 1  # the colour follows the belief
    headless = cosim.run_episode(sc, BeliefPlanner(), make_human("sumo"), seed=1)
    cols = [c for c in headless.trace.columns if c != "plan_time_s"]
    pd.testing.assert_frame_equal(ep.trace[cols], headless.trace[cols])


def test_cli_run_gui_under_xvfb(xvfb, capsys):
    assert main(["run", LANE_SWITCH, "--seed", "1", "--gui", "--gui-delay", "0"]) == 0
    assert "outcome    goal" in capsys.readouterr().out
