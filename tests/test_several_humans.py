"""Several humans in real SUMO (issue 12): two crossing drivers, each with its own belief, in traffic."""

import subprocess
import sys

import numpy as np
import pytest

from sumo_ipl import cosim

from sumo_ipl.cosim import metrics
from sumo_ipl.world import scenario
from sumo_ipl.errors import InputError
from sumo_ipl.humans import make_human
from sumo_ipl.planners import make_planner
from sumo_ipl.world.sumo import Sumo

from conftest import NETWORKS, ROOT

TRAFFIC = ROOT / "routes" / "intersection_traffic.scenario.toml"


@pytest.fixture(scope="module")
def sim():
    return Sumo()


@pytest.fixture(scope="module")
def traffic():
    return scenario.load(NETWORKS / "intersection.net.xml", scenario_file=TRAFFIC)


def _final(trace, column):
    return float(trace[column].dropna().iloc[-1])


def test_each_belief_moves_towards_its_own_humans_intention(traffic, sim):
    """Measured with the ego at its vType's accel and decel (shorter episodes, fewer observations than
    at the old fixed +1 / -2 m/s^2): 41 of 48 final beliefs on the right side, 17 of 24 pairs apart."""
    right = apart = runs = 0
    for order in (("aggressive", "conservative"), ("conservative", "aggressive")):
        for seed in range(12):
            ep = cosim.run_episode(traffic, make_planner("ipl-g"), make_human("table"), intention=order,
                                   seed=seed, sim=sim)
            assert ep.intentions == order and ep.outcome != "collision"
            b = (_final(ep.trace, "belief_conservative"), _final(ep.trace, "belief_conservative_human2"))
            right += sum((p > 0.5) == (it == "conservative") for p, it in zip(b, order))
            apart += (b[0] > 0.5) != (b[1] > 0.5)
            runs += 1
    # each belief follows its own human, not the other's: opposite intentions end on opposite sides
    assert right >= 0.75 * 2 * runs and apart >= 0.6 * runs


def test_every_human_has_its_own_columns_and_counts_for_the_near_miss(traffic, sim):
    ep = cosim.run_episode(traffic, make_planner("myopic"), make_human("table"), setting="unsafe", seed=3, sim=sim)
    t = ep.trace
    for column in ("human2_x_m", "d_H_m_human2", "d_R_m_human2", "intention_human2", "a_H_mps2_human2",
                   "tmtc_s_human2", "belief_conservative_human2"):
        assert column in t
    # the ego meets the northern human 3.2 m earlier along its road
    assert np.allclose(t["d_R_m_human2"], t["d_R_m"] - 3.2)
    m = ep.metrics
    assert m.min_tmtc_s == min(t["tmtc_s"].min(), t["tmtc_s_human2"].min(), t["nearest_tmtc_s"].min())
    # the second human's TMTC is the same computation as the first's, on its own columns
    alone = t.drop(columns=[c for c in t if c.startswith("human_")]).rename(
        columns={c: "human_" + c[len("human2_"):] for c in t if c.startswith("human2_")})
    assert np.array_equal(metrics.tmtc_series(alone, traffic.others[0].tracks).to_numpy(),
                          t["tmtc_s_human2"].to_numpy())


def test_one_human_scenario_is_unchanged_by_the_multi_human_code(scenarios, sim):
    """N = 1 is the same code: no further-human columns, and the same seed the same trace."""
    sc = scenarios["intersection"]
    a = cosim.run_episode(sc, make_planner("ipl-g"), make_human("participant"), seed=5, sim=sim)
    b = cosim.run_episode(sc, make_planner("ipl-g"), make_human("participant"), seed=5, sim=sim)
    assert not [c for c in a.trace if "human2" in c] and a.intentions == (a.intention,)
    assert a.trace.drop(columns="plan_time_s").equals(b.trace.drop(columns="plan_time_s"))


def test_intentions_one_per_human_or_refused(traffic, sim):
    with pytest.raises(InputError, match="one per human"):
        cosim.run_episode(traffic, make_planner("go"), make_human("table"), intention=("aggressive",), sim=sim)
    ep = cosim.run_episode(traffic, make_planner("go"), make_human("table"), intention="conservative", sim=sim)
    assert ep.intentions == ("conservative", "conservative")


def test_a_checks_run_replays_from_the_command_line_it_prints(traffic, sim):
    """`checks --value` prints a `sumo-ipl run` line per run in which oracle-myopic collided: that line runs the
    same episode (its seed, one intention per human, its models) in a fresh SUMO."""
    import shlex

    from sumo_ipl.study.value import replay_command
    line = replay_command(traffic, ROOT / "models", "participant", "go", "unsafe", 4, ("aggressive", "conservative"))
    args = shlex.split(line)
    assert args[:2] == ["sumo-ipl", "run"] and args[args.index("--intention") + 1] == "aggressive,conservative"
    out = subprocess.run([sys.executable, "-m", "sumo_ipl", *args[1:]], capture_output=True, text=True, cwd=ROOT,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    ep = cosim.run_episode(traffic, make_planner("go"), make_human("participant"), setting="unsafe",
                           intention=("aggressive", "conservative"), seed=4, sim=sim)
    summary = {ln.split()[0]: ln.split(maxsplit=1)[1] for ln in out.stdout.splitlines()[1:] if ln.strip()}
    assert summary["outcome"] == ep.outcome and summary["min"] == f"TMTC   {ep.metrics.min_tmtc_s:.2f} s"
    assert "humans aggressive, conservative" in out.stdout.splitlines()[0]


def test_run_prints_every_humans_belief():
    out = subprocess.run([sys.executable, "-m", "sumo_ipl", "run", str(TRAFFIC), "--human", "table", "--seed", "1"],
                         capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert out.returncode == 0, out.stderr
    line = next(ln for ln in out.stdout.splitlines() if ln.strip().startswith("belief"))
    assert "human P(conservative)" in line and "human2 P(conservative)" in line


def test_humans_named_or_found(tmp_path):
    """--humans: ids of the route file's vehicles, or auto (every vehicle whose path crosses the ego's)."""
    text = (ROOT / "routes" / "intersection_traffic.rou.xml").read_text().replace(
        '    <flow id="behind"', '    <vehicle id="parallel" type="human" route="oncoming_route" depart="0" departPos="20"/>\n'
        '    <flow id="behind"')  # (vehicles in departure order, as SUMO reads them)
    routes = tmp_path / "t.rou.xml"
    routes.write_text(text)
    net = NETWORKS / "intersection.net.xml"
    found = scenario.load(net, routes, TRAFFIC, humans="auto")
    assert [v.human.id for v in found.pairs] == ["human", "human2"]  # "parallel" never meets the ego
    assert found.others[0].settings["unsafe"].ranges["d_H_m"] == found.settings["unsafe"].ranges["d_H_m"]
    with pytest.raises(InputError, match="which is the first human"):  # the first human is the first already
        scenario.load(net, routes, TRAFFIC, humans="human")
    with pytest.raises(InputError, match="human 'parallel'.*never meet"):
        scenario.load(net, routes, TRAFFIC, humans="human2,parallel")
    with pytest.raises(InputError, match="'nobody' is not a vehicle"):
        scenario.load(net, routes, TRAFFIC, humans="nobody")
    with pytest.raises(InputError, match="path_crossing"):
        scenario.load(NETWORKS / "lane_switch.net.xml", humans="auto")


# -- streams (issue 17): humans that follow each other -------------------------------------------------
PLATOON = ROOT / "routes" / "intersection_platoon.scenario.toml"
DENSE = ROOT / "routes" / "lane_merge_dense.scenario.toml"


@pytest.fixture(scope="module")
def platoon():
    return scenario.load(NETWORKS / "intersection.net.xml", scenario_file=PLATOON)


@pytest.mark.parametrize("stream", ["platoon", "dense"])
@pytest.mark.parametrize("human", ["table", "participant", "constant"])
def test_a_human_never_drives_into_its_leader(stream, human, sim):
    """In a stream, each policy-driven human keeps a safe gap behind the one ahead (SUMO's leader, the
    ego's own gap rule): whatever its policy asks, no human ever touches another, in either setting, and
    the bumper gaps stay positive. The constant human never brakes by itself: only its leader's gap does."""
    sc = scenario.load(NETWORKS / ("intersection.net.xml" if stream == "platoon" else "lane_merge.net.xml"),
                       scenario_file=PLATOON if stream == "platoon" else DENSE)
    length = sc.human.length_m
    for setting in ("safe", "unsafe"):
        for seed in range(3):
            ep = cosim.run_episode(sc, make_planner("yield"), make_human(human), setting=setting, seed=seed, sim=sim)
            tr = ep.trace
            assert (tr["collisions_other"] == "").all(), tr["collisions_other"].unique()
            roles = ["human", "human2", "human3", "human4", "human5"]
            d = [tr["d_H_m" if r == "human" else f"d_H_m_{r}"] for r in roles]
            present = ~tr[[f"{r}_left" for r in roles]].any(axis=1)  # (a car that left keeps its last place)
            for ahead, behind in zip(d, d[1:]):
                assert ((behind - ahead - length)[present] > 0.5).all()  # bumper gap [m]


def test_a_collision_between_two_humans_is_recorded_with_both_ids(platoon, sim):
    """Two humans inserted overlapping (the second's front 2 m into the first's rear): SUMO reports the
    contact, the trace records it with both ids on the row after the step, and the episode goes on (the
    ego was not involved)."""
    start = scenario.InitialState(30.0, 2.0, 20.0, 5.0, others=((23.0, 5.0), (44.0, 5.0), (56.0, 5.0), (68.0, 5.0)))
    ep = cosim.run_episode(platoon, make_planner("yield"), make_human("constant"), initial=start, seed=1, sim=sim)
    hits = ep.trace.loc[ep.trace["collisions_other"] != "", "collisions_other"]
    assert len(hits) >= 1 and hits.index[0] == 1
    assert set(hits.iloc[0].split(">")) == {"human", "human2"}
    assert not ep.trace["collision"].any() and ep.outcome != "collision" and len(ep.trace) > 2


def test_a_human_held_back_by_its_leader_is_marked_in_the_trace_and_in_its_demonstration_rows(platoon, sim):
    """Constant-speed humans (they never brake by themselves), the second 10 m behind the first and 5 m/s
    faster: the gap behind its leader holds it back. The trace marks exactly the steps in which a human's
    applied a_H is below its own (0: it slowed), the first human (no one ahead) never; its demonstration
    rows flag exactly the periods in which it slowed, and the first human's none."""
    from sumo_ipl.demos.collect import episode_rows

    start = scenario.InitialState(40.0, 2.0, 20.0, 3.0, others=((30.0, 8.0), (60.0, 5.0), (75.0, 5.0), (90.0, 5.0)))
    ep = cosim.run_episode(platoon, make_planner("yield"), make_human("constant"), initial=start, seed=1, sim=sim)
    tr = ep.trace
    for i, role in enumerate(["human", "human2", "human3", "human4", "human5"]):
        a = tr["a_H_mps2" if i == 0 else f"a_H_mps2_{role}"]
        assert ((a < 0) == tr[f"{role}_held"]).all(), role
        rows = episode_rows(ep, platoon, i)
        assert (rows["human"] == role).all() and (rows["held"] == (rows["a_H_mps2"] < 0)).all(), role
    assert tr["human2_held"].any() and not tr["human_held"].any()


@pytest.mark.parametrize("setting", ["safe", "unsafe"])
def test_the_ego_follows_a_human_it_merges_behind(setting, sim):
    """issue 17: once a human has passed its conflict it is a car ahead like any other, the ego's leader
    (before, the intention model's, never a leader); yield keeps a safe gap behind it. Before, yield merged
    behind the last human of the dense merge at full acceleration and drove into it (5 of 40 safe runs
    against the table)."""
    sc = scenario.load(NETWORKS / "lane_merge.net.xml", scenario_file=DENSE)
    followed = 0
    for seed in range(12):
        stepper = cosim.EpisodeStepper(sc, make_planner("yield"), make_human("table"), sim=sim)
        with stepper:
            stepper.reset(seed, setting=setting)
            while not stepper.done:
                if all(d_h >= 0 for d_h, _ in stepper.distances):
                    assert stepper.leader is None  # no background here: no human's front is past its point
                followed += stepper.leader is not None
                stepper.step()
            assert stepper.outcome != "collision", (seed, stepper.episode().trace["collision_with"].iloc[-1])
    assert followed > 0


class _MergeThenStop(make_planner("go").__class__):
    """Accelerates towards the merge, brakes from 8 m before the point (a decision of it) and stands with its front past it,
    short of its goal: a car that merged just ahead of a faster human and then has to stop (a queue ahead)."""

    name = "merge-then-stop"

    def plan(self, obs):
        from sumo_ipl.planners.base import Decision
        from sumo_ipl.world.state import RobotAction
        return Decision(RobotAction.ACCELERATE if obs.d_r_m > 8.0 else RobotAction.DECELERATE)


class _AlwaysOn(make_planner("go").__class__):
    """Always accelerates, but keeps a safe gap behind the car ahead (as every model planner does)."""

    name = "always-on"
    keeps_gap = True

    def plan(self, obs):
        from sumo_ipl.planners.base import Decision
        from sumo_ipl.world.state import RobotAction
        return Decision(RobotAction.ACCELERATE)


@pytest.mark.parametrize("v_r", [6.0, 8.0])
def test_the_ego_never_drives_into_a_human_that_merged_just_ahead_of_it(v_r, sim):
    """A human whose front has passed the point is the ego's leader, as the ego is a human's once the ego's
    front has (the next test). Before, it became one only when its rear had passed, and an ego coming fast
    behind a slow human that merged just ahead could no longer stop (a rear-end 1.4 m past the point; the
    dense merge with published reaction times, oracle-myopic against the table)."""
    sc = scenario.load(NETWORKS / "lane_merge.net.xml")
    start = scenario.InitialState(d_R_m=70.0, v_R_mps=v_r, d_H_m=20.0, v_H_mps=3.0)  # the human merges first
    ep = cosim.run_episode(sc, _AlwaysOn(), make_human("constant"), initial=start, seed=0, sim=sim)
    tr = ep.trace
    assert ep.outcome == "goal" and not tr["collision"].any()
    behind = tr[(tr["d_H_m"] < 0) & (tr["d_R_m"] > tr["d_H_m"])]  # the human's front past the point, the ego behind
    assert len(behind) > 10 and ((behind["d_R_m"] - behind["d_H_m"] - sc.human.length_m) > 0.5).all()  # bumper gap


@pytest.mark.parametrize("human", ["constant", "table", "participant"])
def test_a_human_never_drives_into_the_ego_that_merged_ahead_of_it(human, sim):
    """Once the ego's front has passed a human's point it is a car ahead like any other, that human's
    leader (before, the intention model's business, never a leader). Before, a policy-driven human behind
    drove into an ego that had merged ahead of it and slowed (the dense merge, IPL-G against the table: a
    rear-end collision with the ego 5 m past the point); now it stops behind. The constant human never
    brakes by itself: only the leader's gap does."""
    sc = scenario.load(NETWORKS / "lane_merge.net.xml")
    assert sc.merges and not scenario.load(NETWORKS / "intersection.net.xml").merges
    start = scenario.InitialState(d_R_m=22.0, v_R_mps=7.0, d_H_m=40.0, v_H_mps=8.0)  # the ego merges first
    for seed in range(2):
        ep = cosim.run_episode(sc, _MergeThenStop(), make_human(human), initial=start, seed=seed, sim=sim)
        tr = ep.trace
        behind = tr[(tr["d_R_m"] < 0) & (tr["d_H_m"] > tr["d_R_m"])]  # the ego past the point, the human behind
        assert ep.outcome == "timeout" and tr["ego_speed_mps"].iloc[-1] == 0.0, (human, seed, ep.outcome)
        assert tr["d_R_m"].iloc[-1] < 0 and not tr["collision"].any()
        assert ((behind["d_H_m"] - behind["d_R_m"] - sc.ego.length_m) > 0.5).all()  # bumper gap [m]


def test_the_gap_to_the_car_a_human_follows_is_in_the_trace_and_its_demonstration_rows(platoon, sim):
    """``<role>_leader_gap_m``: the first human of a platoon follows no one (inf); the second, on the first's lane,
    follows it at the bumper-to-bumper gap (the positions' difference less the leader's length);
    a demonstration row's ``leader_gap_m`` is the trace's at its decision, by which a class's acceleration is
    learned per role."""
    from sumo_ipl.demos.collect import episode_rows

    start = scenario.InitialState(40.0, 2.0, 20.0, 3.0, others=((32.0, 3.0), (60.0, 5.0), (75.0, 5.0), (90.0, 5.0)))
    ep = cosim.run_episode(platoon, make_planner("yield"), make_human("constant"), initial=start, seed=1, sim=sim)
    tr = ep.trace.iloc[:-1]  # (the last row applies nothing)
    assert np.isinf(tr["human_leader_gap_m"]).all()
    same = tr["human_lane"] == tr["human2_lane"]
    assert same.sum() > 5
    car = platoon.human
    gap = tr["human_lane_pos_m"] - tr["human2_lane_pos_m"] - car.length_m
    np.testing.assert_allclose(tr.loc[same, "human2_leader_gap_m"], gap[same], atol=1e-6)
    rows = episode_rows(ep, platoon, 1)
    at = ep.trace.set_index("step").loc[rows["decision"] * platoon.steps_per_decision, "human2_leader_gap_m"]
    np.testing.assert_array_equal(rows["leader_gap_m"].to_numpy(), at.to_numpy())
