"""Benchmark the intention POMDP-lite planner: time per decision and agreement with a deep reference.

For each scenario, real SUMO episodes (``cosim.run_episode``; both settings, both intentions) are run with the
planner; every decision's planning time comes from the trace's ``plan_time_s`` (the co-simulation times each
``plan`` call; belief update included). The episodes run ``--runs`` times over (default 3), and as the
co-simulation is reproducible every run makes the same decisions (checked): a decision's time is the least of
its times, what the planner costs with the shared machine's slow seconds left out (a core's speed here varies
up to twice over from one second to the next); the first run's times are printed too, as "live". From the
decisions of those episodes a sample of states (with the belief the planner held there) is drawn, and the
planner's choice is compared with that of the same planner searching a much larger tree (default: 7
one-decision levels, 3.5 s, every level branching on the human: 729 times the leaves of the default, whose
five levels branch on the human in the first three, ``SearchConfig.human_levels``). A different choice counts
as agreeing only on an exact tie in the reference's Q (``TIE_RTOL``).
With exploration (ipl, ipl-g) a deeper search is also a different objective, as eq. 5's bonus is a reward of
every level: so a second reference searches as deep with the bonus on the default's own levels only
(``SearchConfig.bonus_levels``), the default's objective solved further (``agreement_same_objective``; for
myopic the two references are one). ``--also LEVELS[@H]`` (repeatable) puts other budgets beside the default,
each with its agreement and its median time per decision on the same states: how agreement grows with depth,
and what it costs (``@H``: only the first H levels branch on the human; without it, every level). With
``--humans 1,2,4`` it also times a decision with N humans, one belief each: every sampled state gets N - 1
further humans (the pair views of the same conflict), each with the human part -- d_H, v_H and the human's
history -- of another sampled decision, and the planner decides there from fresh beliefs (belief update and
search, as in an episode). ``--streams`` (default: the shipped stream scenarios, five humans each) also times
every decision of real co-simulation episodes of those scenarios, the same planner against the same human, as
it times the single-human tasks' (no agreement: a seven-level reference with five humans takes seconds per
state). Ends with one line of ``key=value`` figures.

    python eval/bench_planner.py [--states 100] [--episodes 6] [--runs 3] [--planner ipl-g] [--humans 1,2,4]
                                 [--also 1,1,1,1 --also 1,1,1,1,1@3] [--streams FILE,FILE]

One core: run it alone (``taskset -c 0`` to pin it); numpy's thread pools are limited to one thread.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from sumo_ipl import cosim
from sumo_ipl.world import scenario  # noqa: E402
from sumo_ipl.humans import HUMANS, make_human  # noqa: E402
from sumo_ipl.planners import PLANNERS  # noqa: E402
from sumo_ipl.planners.ipl import IntentionPlanner  # noqa: E402
from sumo_ipl.planners.search import SearchConfig  # noqa: E402
from sumo_ipl.world.sumo import Sumo  # noqa: E402
from sumo_ipl.world.state import INTENTIONS  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
#: A choice that differs from the reference's counts as agreement only when the reference values both
#: actions the same to this relative tolerance (an exact tie broken differently); no close call counts.
TIE_RTOL = 1e-9
NAMES = ("intersection", "lane_merge", "lane_switch")
STREAMS = ("routes/intersection_platoon.scenario.toml", "routes/lane_merge_dense.scenario.toml")


def _levels(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: give decisions per level, e.g. 1,1,1,1") from None


def _budget(text: str) -> SearchConfig:
    """``LEVELS[@H]``: the search of those levels, the first H of them branching on the human (all without @H)."""
    levels, _, human = text.partition("@")
    try:
        return SearchConfig(level_decisions=_levels(levels), human_levels=int(human) if human else None)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: give LEVELS[@H], e.g. 1,1,1,1,1@3") from None


def _name(cfg: SearchConfig) -> str:
    text = "-".join(map(str, cfg.level_decisions))
    return text if cfg.human_levels is None else f"{text}@{cfg.human_levels}"


def sample_states(sc, planner_name, human_name, episodes, sim, runs=1):
    """Run the episodes ``runs`` times over; return each decision's plan time [s] -- the least of its ``runs``
    times, and its time in the first run -- and the (observation, belief, action) of every decision. The
    co-simulation is reproducible, so every run of an episode makes the same decisions (checked): a decision's
    least time is what the planner costs, its first time what one live run paid. (On a shared machine a core's
    speed varies up to twice over from one second to the next, so each run goes through all the episodes.)"""
    cases = [(s, i, seed) for s in ("safe", "unsafe") for i in INTENTIONS for seed in range(episodes)]
    times, actions, states = [], [], []
    for run in range(runs):
        run_times, run_actions = [], []
        for setting, intention, seed in cases:
            planner = PLANNERS[planner_name]()
            seen = []
            plan = planner.plan

            def recording_plan(obs, plan=plan, planner=planner, seen=seen):
                d = plan(obs)
                seen.append((obs, planner.belief_.probs.copy(), d.action))
                return d

            planner.plan = recording_plan
            ep = cosim.run_episode(sc, planner, make_human(human_name), setting=setting,
                                   intention=intention, seed=seed, sim=sim)
            run_times.append(ep.trace["plan_time_s"].dropna().to_numpy())
            run_actions += [a for _, _, a in seen]
            if run == 0:
                states += seen
        times.append(np.concatenate(run_times))
        actions.append(run_actions)
    if any(a != actions[0] for a in actions[1:]):
        raise RuntimeError(f"{sc.name}: a repeated episode decided differently: the co-simulation is not reproducible")
    return np.min(times, axis=0), times[0], states


def _agrees(a, r, q_ref) -> bool:
    """Does choice ``a`` agree with the reference's ``r``: the same, or an exact tie in its Q?"""
    return a is r or q_ref[r] - q_ref[a] <= TIE_RTOL * max(1.0, abs(q_ref[r]))


def choice(planner: IntentionPlanner, obs, belief):
    planner.belief_.probs = belief.copy()
    q, _ = planner.q_values(obs)
    return planner.choose(obs, q), q


def with_others(obs, donors):
    """``obs`` with one further human per donor observation: the donor's d_H, v_H and a_H history
    against this observation's ego."""
    views = []
    for d in donors:
        history = tuple((a_r, a_h) for (a_r, _), (_, a_h) in zip(obs.history[-len(d.history):], d.history)) \
            if d.history and obs.history else ()
        views.append(dataclasses.replace(obs, d_h_m=d.d_h_m, v_h_mps=d.v_h_mps, history=history,
                                         human_passed=d.human_passed))
    return dataclasses.replace(obs, others=tuple(views))


def time_humans(sc, planner_name, states, n, rng, runs=3):
    """Median and p99 time [s] of one decision (``plan``: updates and search) with ``n`` humans: each state's
    least time over ``runs`` passes through all the states (as :func:`sample_states` takes its least)."""
    scn = dataclasses.replace(sc, others=tuple(sc for _ in range(n - 1)))
    views = [with_others(s[0], [states[j][0] for j in rng.choice(len(states), size=n - 1)]) for s in states]
    times = np.full(len(views), np.inf)
    for _ in range(runs):
        for i, o in enumerate(views):
            p = PLANNERS[planner_name]()
            p.reset(scn, np.random.default_rng(0))
            t0 = time.perf_counter()
            p.plan(o)
            times[i] = min(times[i], time.perf_counter() - t0)
    return np.median(times), np.percentile(times, 99)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, default=100, help="sampled states per scenario for the agreement")
    ap.add_argument("--episodes", type=int, default=6, help="episodes per setting and intention")
    ap.add_argument("--planner", default="ipl-g", choices=("ipl-g", "ipl", "myopic"))
    ap.add_argument("--human", default="table" if "table" in HUMANS else "sumo")
    ap.add_argument("--reference", type=_levels, default=(1,) * 7, help="levels of the reference search")
    ap.add_argument("--also", type=_budget, action="append",
                    help="another budget LEVELS[@H] to compare: decisions per level, the first H levels branching "
                         "on the human (all without @H); repeatable; default 1,1,1,1 (four full levels)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--runs", type=int, default=3,
                    help="times each decision is timed (the episodes run again, the same decisions): its least time "
                         "is the planner's cost, with the machine's slow seconds left out; the first is the live one")
    ap.add_argument("--scenarios", default=",".join(NAMES))
    ap.add_argument("--humans", default="", help="also time decisions with these numbers of humans, e.g. 1,2,4")
    ap.add_argument("--streams", default=",".join(STREAMS),
                    help="scenario files whose episodes' decisions are timed too (comma-separated; '' for none)")
    args = ap.parse_args(argv)
    args.also = args.also or [_budget("1,1,1,1")]
    if args.runs < 1:
        ap.error(f"--runs {args.runs}: give 1 or more")

    sim = Sumo()
    rng = np.random.default_rng(args.seed)
    default = SearchConfig()
    figures: dict[str, str] = {}
    all_times, all_live, all_agree, all_same, all_humans = [], [], [], [], {}
    all_also = {b: ([], []) for b in args.also}  # per budget: agreement, time per state [s]
    for name in args.scenarios.split(","):
        sc = scenario.load(ROOT / "networks" / f"{name}.net.xml")
        times, live, states = sample_states(sc, args.planner, args.human, args.episodes, sim, args.runs)
        pick = rng.choice(len(states), size=min(args.states, len(states)), replace=False)
        base = PLANNERS[args.planner]()
        ref = PLANNERS[args.planner](config=SearchConfig(level_decisions=args.reference, human_levels=None))
        # the default's objective: its bonus levels, which are the reference's first levels only when those have
        # the default's lengths (else the two objectives differ and there is no same-objective reference)
        n_bonus = len(default.level_decisions) - 1
        same = PLANNERS[args.planner](config=SearchConfig(level_decisions=args.reference, human_levels=None,
                                                          bonus_levels=n_bonus)) \
            if args.reference[:n_bonus] == default.level_decisions[:n_bonus] else None
        also = {b: PLANNERS[args.planner](config=b) for b in args.also}
        for p in (base, ref, *([same] if same else []), *also.values()):
            p.reset(sc, np.random.default_rng(0))
        agree, agree_also, also_s, regret, ref_s = [], {b: [] for b in args.also}, {b: [] for b in args.also}, [], []
        agree_same = []
        for i in pick:
            obs, belief, taken = states[i]
            a, _ = choice(base, obs, belief)
            assert a is taken  # the benchmark re-plans exactly what the episode decided
            t0 = time.perf_counter()
            r, q_ref = choice(ref, obs, belief)
            ref_s.append(time.perf_counter() - t0)
            agree.append(_agrees(a, r, q_ref))
            if same is None:  # no same-objective reference for this --reference
                agree_same.append(np.nan)
            else:  # (myopic: the two references are one)
                agree_same.append(_agrees(a, *choice(same, obs, belief)) if base.beta > 0 else agree[-1])
            for b, p in also.items():
                t0 = time.perf_counter()
                c, _ = choice(p, obs, belief)
                also_s[b].append(time.perf_counter() - t0)
                agree_also[b].append(_agrees(c, r, q_ref))
            regret.append(q_ref[r] - q_ref[a])
        agree, agree_same = np.array(agree), np.array(agree_same)
        also_text = ", ".join(f"levels {_name(b)}: {np.mean(agree_also[b]):.1%} at {np.median(also_s[b]) * 1e3:.1f} ms"
                              for b in args.also)
        med, p99 = np.median(times) * 1e3, np.percentile(times, 99) * 1e3
        print(f"{name}: {len(times)} decisions in {4 * args.episodes} episodes; plan time median {med:.2f} ms, "
              f"p99 {p99:.2f} ms, max {times.max() * 1e3:.2f} ms (least of {args.runs} runs; live p99 "
              f"{np.percentile(live, 99) * 1e3:.2f} ms); agreement with levels {args.reference} "
              f"on {len(pick)} states: {agree.mean():.1%} ({also_text}); with the default's bonus levels "
              f"{agree_same.mean():.1%}; "
              f"mean regret {np.mean(regret):.3f} (max {np.max(regret):.3f}) in reference Q; "
              f"reference {np.median(ref_s) * 1e3:.0f} ms/state", flush=True)
        figures |= {f"{name}_median_ms": f"{med:.2f}", f"{name}_p99_ms": f"{p99:.2f}",
                    f"{name}_live_p99_ms": f"{np.percentile(live, 99) * 1e3:.2f}",
                    f"{name}_agreement": f"{agree.mean():.3f}",
                    f"{name}_agreement_same_objective": f"{agree_same.mean():.3f}"}
        for n in (int(x) for x in args.humans.split(",") if x):
            med_n, p99_n = time_humans(sc, args.planner, [states[i] for i in pick], n, rng, args.runs)
            print(f"{name}: {n} human(s): decision median {med_n * 1e3:.2f} ms, p99 {p99_n * 1e3:.2f} ms "
                  f"(least of {args.runs} per state, {len(pick)} states)", flush=True)
            figures[f"{name}_humans{n}_median_ms"] = f"{med_n * 1e3:.2f}"
            all_humans.setdefault(n, []).append(med_n)
        all_times.append(times)
        all_live.append(live)
        all_agree.append(agree)
        all_same.append(agree_same)
        for b in args.also:
            all_also[b][0].extend(agree_also[b])
            all_also[b][1].extend(also_s[b])
    for path in (p for p in args.streams.split(",") if p):
        sc = scenario.resolve(ROOT / path)
        times, live, _ = sample_states(sc, args.planner, args.human, args.episodes, sim, args.runs)
        med, p99 = np.median(times) * 1e3, np.percentile(times, 99) * 1e3
        print(f"{sc.name}: {len(sc.pairs)} humans, {len(times)} decisions in {4 * args.episodes} episodes; plan time "
              f"median {med:.2f} ms, p99 {p99:.2f} ms, max {times.max() * 1e3:.2f} ms (least of {args.runs} runs; "
              f"live p99 {np.percentile(live, 99) * 1e3:.2f} ms)", flush=True)
        figures |= {f"{sc.name}_median_ms": f"{med:.2f}", f"{sc.name}_p99_ms": f"{p99:.2f}",
                    f"{sc.name}_live_p99_ms": f"{np.percentile(live, 99) * 1e3:.2f}"}
    times, agree = np.concatenate(all_times), np.concatenate(all_agree)
    also_figures = {}
    for b, (ag, ts) in all_also.items():
        name = _name(b)
        also_figures |= {f"agreement_levels_{name}": f"{np.mean(ag):.3f}",
                         f"levels_{name}_median_ms": f"{np.median(ts) * 1e3:.2f}"}
    figures = {"planner": args.planner, "levels": _name(default),
               "median_ms": f"{np.median(times) * 1e3:.2f}", "p99_ms": f"{np.percentile(times, 99) * 1e3:.2f}",
               "live_p99_ms": f"{np.percentile(np.concatenate(all_live), 99) * 1e3:.2f}",
               **{f"humans{n}_median_ms": f"{np.median(v) * 1e3:.2f}" for n, v in all_humans.items()},
               "agreement": f"{agree.mean():.3f}",
               "agreement_same_objective": f"{np.concatenate(all_same).mean():.3f}", **also_figures,
               "decisions": str(times.size),
               "states": str(agree.size), **figures}
    print(" ".join(f"{k}={v}" for k, v in figures.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
