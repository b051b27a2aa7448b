"""The study's Markdown report: each of the paper's findings beside ours, with paired statistics.

Paired tests, since every planner met the same runs: near-miss rates by McNemar's exact test
(a two-sided binomial test on the discordant pairs), time costs by the Wilcoxon signed-rank test.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .choose import episode_cost
from .figures import DAILY_TRAFFIC_NEAR_MISS
from .paired import mcnemar_p, mean_ci, share_ci, signed_rank_p
from .summary import episodes_frame, to_markdown

ALPHA = 0.05
#: Mean costs [s] closer than this are a tie (the time step is 0.1 s: equal means differ in the last bits of
#: their sums only); "IPL is the fastest" needs IPL alone fastest.
TIE_S = 1e-9


def _in(frame: pd.DataFrame, cell: tuple[str, str], st: str) -> pd.DataFrame:
    """The rows of one (scenario, human) cell and setting."""
    return frame[(frame.scenario == cell[0]) & (frame.human == cell[1]) & (frame.setting == st)]


def _paired(df: pd.DataFrame, cell: tuple[str, str], st: str, a: str, b: str) -> pd.DataFrame:
    sel = _in(df[df.outcome != "error"], cell, st)
    x = sel[sel.reported == a].set_index("run")
    y = sel[sel.reported == b].set_index("run")
    return x.join(y, how="inner", suffixes=("_a", "_b"))


def near_miss_p(pairs: pd.DataFrame) -> float:
    """Two-sided exact McNemar p-value for near-miss (a) vs near-miss (b)."""
    return mcnemar_p(pairs.near_miss_a, pairs.near_miss_b)


def paired_costs(pairs: pd.DataFrame) -> tuple[pd.Series, pd.Series]:
    """The time costs (:func:`~.choose.episode_cost`) of both sides of paired runs."""
    return tuple(pairs.apply(lambda r: episode_cost({k[:-2]: v for k, v in r.items() if k.endswith(side)}), axis=1)
                 for side in ("_a", "_b"))


def wilcoxon_p(pairs: pd.DataFrame) -> float:
    """Two-sided Wilcoxon signed-rank p-value on paired time costs."""
    ca, cb = paired_costs(pairs)
    return signed_rank_p((ca - cb).to_numpy())


def _cost(df, cell, st, p) -> float:
    sel = _in(df[(df.reported == p) & (df.outcome != "error")], cell, st)
    return float(sel.apply(lambda r: episode_cost(r.to_dict()), axis=1).mean()) if len(sel) else math.nan


def _nm(table, cell, st, p) -> float:
    r = _in(table[table.planner == p], cell, st)
    return float(r.near_miss_rate.iloc[0]) if len(r) else math.nan


def _task(cell: tuple[str, str], humans: list[str]) -> str:
    """A (scenario, human) cell as the report names it: the human only when there are several."""
    return cell[0] if len(humans) == 1 else f"{cell[0]} ({cell[1]})"


def _verdict(ok: bool | None) -> str:
    return "n/a" if ok is None else ("**holds**" if ok else "**does not hold**")


def _header(df: pd.DataFrame, humans: list[str], meta: dict) -> list[str]:
    """The report's title and its first paragraph: the episodes, humans, beta, heuristic k and the tests."""
    betas = meta.get("beta") or {}
    beta_text = ", ".join(f"{sc} {b:g}" for sc, b in betas.items()) if isinstance(betas, dict) else str(betas)
    swept = bool(meta.get("beta_sweep"))
    sweep_human = (meta.get("config", {}).get("humans") or humans or ["?"])[0]
    return [f"# Study `{meta.get('config', {}).get('name', '?')}`: the paper's findings beside ours", "",
            f"Episodes: {len(df)} (main phase), humans: {', '.join(humans) or '–'}. beta per scenario: "
            f"{beta_text or '–'} ({'chosen by a sweep on IPL against ' + sweep_human if swept else 'fixed'}); "
            f"heuristic k = {meta.get('heuristic_k')} (best of {meta.get('config', {}).get('heuristic_k')}). "
            "Paired tests (same runs for every planner): McNemar exact for near-misses, Wilcoxon "
            f"signed-rank for time cost (T(goal), a failure counting as the time limit); alpha = {ALPHA}.", ""]


def _finding(title: str, rows: list[tuple[tuple[str, str], bool | None, str]], humans: list[str],
             setting: str, gates: dict) -> list[str]:
    """One finding's section: a (task, verdict, evidence) row per cell. A cell whose adequacy gate in the
    finding's ``setting`` did not pass (``gates``, from :func:`_gates`) is "not testable here", with the
    gate's reason, whatever its evidence says (docs/human_model.md, "The adequacy gate")."""
    lines = [f"## {title}", "", "| task | verdict | evidence |", "|---|---|---|"]
    for cell, ok, ev in rows:
        verdict = gates.get((cell, setting), (None, None, "pass"))[2]
        reason = verdict.removeprefix("not testable: ") if verdict.startswith("not testable") else f"gate {verdict}"
        shown = _verdict(ok) if verdict == "pass" else f"not testable here ({reason})"
        lines.append(f"| {_task(cell, humans)} | {shown} | {ev} |")
    return lines + [""]


def _safe_exploration_is_faster(df, cells, have) -> list[tuple]:
    """Finding 1 (safe): active exploration (IPL, IPL-G) reaches the goal faster than myopic and heuristic."""
    rows = []
    for cell in cells:
        if not {"ipl", "ipl-g", "myopic", "heuristic"} <= have:
            rows.append((cell, None, "needs myopic, heuristic, ipl and ipl-g"))
            continue
        ev, ok = [], True
        for a in ("ipl", "ipl-g"):
            for b in ("myopic", "heuristic"):
                pairs = _paired(df, cell, "safe", a, b)
                ca, cb, p = _cost(df, cell, "safe", a), _cost(df, cell, "safe", b), wilcoxon_p(pairs)
                ok &= ca < cb and p < ALPHA
                ev.append(f"{a} {ca:.2f} s vs {b} {cb:.2f} s (p={p:.2g})")
        rows.append((cell, ok, "; ".join(ev)))
    return rows


def _safe_near_misses_are_rare(table, cells, have) -> list[tuple]:
    """Finding 2 (safe): near-miss rate < 0.02 for every planner."""
    rows = []
    for cell in cells:
        rates = {p: _nm(table, cell, "safe", p) for p in ("myopic", "heuristic", "ipl", "ipl-g") if p in have}
        rows.append((cell, all(r < 0.02 for r in rates.values()) if rates else None,
                     ", ".join(f"{p} {r:.3f}" for p, r in rates.items())))
    return rows


def _unsafe_ipl_is_fastest(df, table, cells, have) -> list[tuple]:
    """Finding 3 (unsafe): IPL is the fastest but has many near-misses (above 0.35 at the intersection)."""
    rows = []
    for cell in cells:
        if "ipl" not in have:
            rows.append((cell, None, "needs ipl"))
            continue
        costs = {p: _cost(df, cell, "unsafe", p) for p in ("myopic", "heuristic", "ipl", "ipl-g") if p in have}
        least = min(costs.values())
        fastest = [p for p, c in costs.items() if c - least <= TIE_S]  # a tie is no planner's win
        nm = _nm(table, cell, "unsafe", "ipl")
        ok = fastest == ["ipl"] and (nm > DAILY_TRAFFIC_NEAR_MISS if cell[0] == "intersection" else True)
        rows.append((cell, ok, f"fastest: {' = '.join(fastest)} ({', '.join(f'{p} {c:.2f} s' for p, c in costs.items())}); "
                     f"IPL near-miss rate {nm:.3f}"))
    return rows


def _unsafe_guidance_avoids_near_misses(df, table, cells, have) -> list[tuple]:
    """Finding 4 (unsafe): IPL-G has significantly fewer near-misses than IPL in every task."""
    rows = []
    for cell in cells:
        if not {"ipl", "ipl-g"} <= have:
            rows.append((cell, None, "needs ipl and ipl-g"))
            continue
        pairs = _paired(df, cell, "unsafe", "ipl-g", "ipl")
        a, b, p = _nm(table, cell, "unsafe", "ipl-g"), _nm(table, cell, "unsafe", "ipl"), near_miss_p(pairs)
        rows.append((cell, a < b and p < ALPHA, f"IPL-G {a:.3f} vs IPL {b:.3f} (McNemar p={p:.2g}, {len(pairs)} pairs)"))
    return rows


def _unsafe_heuristic_2_near_misses(table, cells, have, meta) -> list[tuple]:
    """Finding 5 (unsafe): heuristic-2 has many near-misses (above daily traffic, or twice IPL-G's)."""
    rows = []
    h2 = "heuristic" if meta.get("heuristic_k") == 2 else "heuristic-2"
    for cell in cells:
        if h2 not in have:
            rows.append((cell, None, "heuristic-2 not run"))
            continue
        nm = _nm(table, cell, "unsafe", h2)
        best_ipl_g = _nm(table, cell, "unsafe", "ipl-g") if "ipl-g" in have else math.nan
        rows.append((cell, nm > DAILY_TRAFFIC_NEAR_MISS or (not math.isnan(best_ipl_g) and nm > 2 * best_ipl_g),
                     f"heuristic-2 {nm:.3f} (IPL-G {best_ipl_g:.3f}, daily traffic {DAILY_TRAFFIC_NEAR_MISS})"))
    return rows


def report(records: list[dict], table: pd.DataFrame, meta: dict) -> str:
    """The Markdown report: the header, the paper's five findings, the sections of the planners that were
    run (adequacy gate, value of information, time to know, shared belief) and the summary table."""
    df = episodes_frame(records)
    humans = list(dict.fromkeys(table.human)) if len(table) else []
    cells = [(sc, h) for sc in dict.fromkeys(table.scenario) for h in humans] if len(table) else []
    have = set(table.planner) if len(table) else set()
    gates = _gates(df, cells) if {"yield", "oracle-rule", "oracle-myopic", "myopic"} <= have else {}
    lines = _header(df, humans, meta)
    lines += _finding("Safe to explore: IPL and IPL-G reach the goal faster than myopic and heuristic",
                      _safe_exploration_is_faster(df, cells, have), humans, "safe", gates)
    lines += _finding("Safe to explore: near-miss rate below 0.02 for all planners",
                      _safe_near_misses_are_rare(table, cells, have), humans, "safe", gates)
    lines += _finding("Unsafe to explore: IPL is fastest, with many near-misses (above 0.35 at the intersection)",
                      _unsafe_ipl_is_fastest(df, table, cells, have), humans, "unsafe", gates)
    lines += _finding("Unsafe to explore: IPL-G has significantly fewer near-misses than IPL",
                      _unsafe_guidance_avoids_near_misses(df, table, cells, have), humans, "unsafe", gates)
    lines += _finding("Unsafe to explore: heuristic-2 has many near-misses (above daily traffic, or twice IPL-G's)",
                      _unsafe_heuristic_2_near_misses(table, cells, have, meta), humans, "unsafe", gates)
    if gates:
        lines += adequacy_gate(gates, humans)
    if {"myopic", "oracle-myopic"} <= have:
        lines += value_of_information(df, cells, humans)
    learners = [p for p in ("myopic", "ipl", "ipl-g") if p in have]
    if learners and "series" in df:
        lines += time_to_know(df, cells, humans, learners)
    if {"ipl-g", "ipl-g-shared"} <= have:
        lines += shared_belief(df, cells, humans)
    lines += ["## Summary table", "", to_markdown(table)]
    return "\n".join(lines) + "\n"


def _goal_diff(df: pd.DataFrame, cell: tuple[str, str], st: str, a: str, b: str):
    """Paired T(goal) of ``a`` and ``b`` over the runs where both reached the goal: (those pairs, the
    differences a - b)."""
    pairs = _paired(df, cell, st, a, b)
    both = pairs[(pairs.outcome_a == "goal") & (pairs.outcome_b == "goal")]
    return both, (both.t_goal_s_a.astype(float) - both.t_goal_s_b.astype(float)).to_numpy()


def _ci_text(d) -> str:
    """'mean (low to high)' of paired differences, '–' with fewer than 2."""
    m, half = mean_ci(d)
    return "–" if len(d) < 2 else f"{m:.2f} ({m - half:.2f} to {m + half:.2f})"


def _gates(df: pd.DataFrame, cells: list[tuple[str, str]]) -> dict:
    """The gate of docs/human_model.md per (cell, setting) (:func:`sumo_ipl.study.value.gate`): (each of
    yield, oracle-rule, oracle-myopic and myopic's mean cost [s], their collisions, the verdict, the share's 95 %
    interval over the runs its three planners all met, :func:`~.paired.share_ci`); cost =
    T(goal), a run that does not reach the goal counted as its time limit. A cell without all four is left out."""
    from .value import episode_cost_s, gate, stake

    out = {}
    for cell in cells:
        for st in ("safe", "unsafe"):
            cost, col, runs = {}, {}, {}
            for p in ("yield", "oracle-rule", "oracle-myopic", "myopic"):
                rows = _in(df[(df.reported == p) & (df.outcome != "error")], cell, st)
                if rows.empty:
                    break
                t = episode_cost_s(rows.outcome, rows.t_goal_s.astype(float), rows.time_limit_s.astype(float))
                cost[p], col[p] = float(np.mean(t)), int((rows.outcome == "collision").sum())
                runs[p] = pd.Series(t, index=rows.run.to_numpy())
            if len(cost) == 4:
                paired = pd.DataFrame(runs).drop(columns="myopic").dropna()  # the runs the share's three all met
                ci = share_ci(paired["yield"] - paired["oracle-myopic"], stake(paired))
                out[cell, st] = (cost, col, gate(st, cost, col), ci)
    return out


def adequacy_gate(gates: dict, humans: list[str]) -> list[str]:
    """The report's section of the gate (:func:`_gates`): the world's stake cost(yield) - cost(oracle-rule),
    the share of it oracle-myopic realises, its collisions against yield's, the verdict."""
    from .value import SHARE_MIN, STAKE_MIN_S, oracle_share, stake

    lines = ["## The adequacy gate: the world's stake and the oracle's share", "",
             "Written down before the study (docs/human_model.md, \"The adequacy gate\"). cost = T(goal), a run "
             "that does not reach the goal counted as the time limit; stake = cost(yield) − cost(oracle-rule) "
             "(oracle-rule claims while every human not held behind a conservative one is conservative, and waits "
             "for an aggressive one it could not go ahead of, by passing behind it); where the stake "
             f"is at least {STAKE_MIN_S:g} s oracle-myopic must realise {SHARE_MIN:.0%} of it, "
             "(cost(yield) − cost(oracle-myopic)) / stake, and it may collide no more often than yield (never "
             "when safe); oracle-rule's collisions, each counted at the time limit, show how far its stake can be "
             "trusted. A cell that is not testable or fails has its findings about exploration shown as "
             "\"not testable here\" above.", "",
             "| task | setting | cost yield / oracle-rule / oracle-myopic / myopic [s] | stake [s] | "
             "share (95 % interval) | "
             "collisions oracle-myopic / yield / oracle-rule | gate |", "|---|---|---|---|---|---|---|"]
    for (cell, st), (cost, col, verdict, (low, high)) in gates.items():
        share = oracle_share(cost)
        interval = "" if math.isnan(low) else f" ({low:.0%} to {high:.0%})"
        share_text = "–" if math.isnan(share) else f"{share:.0%}{interval}"
        lines.append(f"| {_task(cell, humans)} | {st} | {cost['yield']:.2f} / {cost['oracle-rule']:.2f} / "
                     f"{cost['oracle-myopic']:.2f} / {cost['myopic']:.2f} | {stake(cost):.2f} | "
                     f"{share_text} | {col['oracle-myopic']} / {col['yield']} / "
                     f"{col['oracle-rule']} | "
                     f"{verdict} |")
    return lines + [""]


def value_of_information(df: pd.DataFrame, cells: list[tuple[str, str]], humans: list[str]) -> list[str]:
    """The value of perfect information about the intention: mean T(goal) of myopic minus that of
    oracle-myopic (myopic with its belief fixed to the true intention), over the paired runs where
    both reached the goal, with a 95 % t-interval and the Wilcoxon signed-rank p-value; with
    prior-myopic run too, what updating the belief is worth (prior-myopic minus myopic, paired the same
    way)."""
    prior = "prior-myopic" in set(df.reported)
    lines = ["## Value of perfect information (myopic − oracle-myopic)", "",
             "Mean T(goal) of myopic minus mean T(goal) of oracle-myopic over the paired runs where both "
             "reached the goal (95 % t-interval; Wilcoxon signed-rank p). Positive: knowing the intention "
             "saves time.", "",
             "'oracle: aggressive / conservative' is what the intention changes for the robot that knows it: "
             "oracle-myopic's mean T(goal) against aggressive humans and against conservative ones. Knowing "
             "can only be worth much where these differ; a robot that does not know gains at most the part it "
             "cannot learn on the way.", ""]
    head = "| task | setting | pairs | myopic [s] | oracle-myopic [s] | VPI [s] (95 % CI) | p | oracle: aggressive / conservative [s] |"
    if prior:
        lines += ["'updating worth' is prior-myopic (myopic whose belief never leaves the prior) minus myopic, "
                  "over the runs where both reached the goal: what the belief's updates add to a look-ahead "
                  "that already branches on the human's answer. Where it is about as large as the VPI, myopic "
                  "learns on the way nearly all that knowing would give.", ""]
        head += " updating worth [s] (95 % CI) |"
    lines += [head, "|" + "---|" * (head.count("|") - 1)]
    for cell in cells:
        for st in ("safe", "unsafe"):
            both, d = _goal_diff(df, cell, st, "myopic", "oracle-myopic")
            row = f"| {_task(cell, humans)} | {st} | {len(d)} | "
            if len(d) < 2:
                row += "– | – | – | – | – |"
            else:
                by = both.groupby("intention_b").t_goal_s_b.mean()
                split = " / ".join(f"{by[i]:.2f}" if i in by else "–" for i in ("aggressive", "conservative"))
                row += (f"{both.t_goal_s_a.astype(float).mean():.2f} | {both.t_goal_s_b.astype(float).mean():.2f} | "
                        f"{_ci_text(d)} | {signed_rank_p(d):.2g} | {split} |")
            if prior:
                row += f" {_ci_text(_goal_diff(df, cell, st, 'prior-myopic', 'myopic')[1])} |"
            lines.append(row)
    return lines + [""]


#: The belief "knows" the intention once it puts at least this on the true one (0.5 -> 0.9: docs/human_model.md).
KNOW_P = 0.9


def know_time_s(series: dict, intention: str) -> float:
    """The first decision time [s] at which the belief (an episode record's ``series``) puts at least
    :data:`KNOW_P` on the true ``intention`` (of the first human); NaN if it never does."""
    if not isinstance(series, dict):
        return math.nan
    for t, b in zip(series.get("t_s", []), series.get("belief_conservative", [])):
        if b is not None and (b if intention == "conservative" else 1.0 - b) >= KNOW_P:
            return float(t)
    return math.nan


def time_to_know(df: pd.DataFrame, cells: list[tuple[str, str]], humans: list[str], planners: list[str]) -> list[str]:
    """How soon each learning planner's belief knows the first human's intention (the paper's mechanism:
    exploring should make it know in more runs, or sooner, than myopic), and the reference (IPL-G)
    against myopic on the same runs: in how many more runs it knew (McNemar), and how much sooner where
    both knew (Wilcoxon)."""
    ref = "ipl-g" if "ipl-g" in planners else planners[-1]
    lines = ["## How soon the belief knows the intention", "",
             f"Per planner: the share of runs in which its belief came to put at least {KNOW_P} on the first "
             f"human's true intention, and the mean time [s] it took in those runs. The last columns compare "
             f"{ref} with myopic on the same runs: the runs only {ref} knew minus those only myopic knew "
             f"(McNemar p), and {ref} minus myopic in time over the runs where both knew (Wilcoxon p; "
             "negative: exploring learned sooner).", "",
             "| task | setting | " + " | ".join(f"{p}: knew, mean t [s]" for p in planners) +
             f" | only {ref} − only myopic knew (p) | {ref} − myopic [s] (p) |",
             "|---|---|" + "---|" * (len(planners) + 2)]
    main = df[df.outcome != "error"]
    for cell in cells:
        for st in ("safe", "unsafe"):
            sel = _in(main, cell, st)
            t = {p: sel[sel.reported == p].set_index("run").apply(
                lambda r: know_time_s(r["series"], r["intention"]), axis=1) for p in planners}
            if not any(len(v) for v in t.values()):
                continue
            cols = [f"{np.isfinite(v).mean():.2f}, {v[np.isfinite(v)].mean():.2f}" if len(v) else "–"
                    for v in t.values()]
            knew = sooner = "–"
            if "myopic" in t and ref != "myopic":
                pair = pd.concat([t[ref], t["myopic"]], axis=1, join="inner").to_numpy()
                k = np.isfinite(pair)
                knew = f"{int((k[:, 0] & ~k[:, 1]).sum()) - int((~k[:, 0] & k[:, 1]).sum()):+d} " \
                       f"({mcnemar_p(k[:, 0], k[:, 1]):.2g})"
                d = (pair[:, 0] - pair[:, 1])[k.all(axis=1)]
                if len(d):
                    sooner = f"{d.mean():+.2f} ({signed_rank_p(d):.2g})"
            lines.append(f"| {_task(cell, humans)} | {st} | " + " | ".join(cols) + f" | {knew} | {sooner} |")
    return lines + [""]


def shared_belief(df: pd.DataFrame, cells: list[tuple[str, str]], humans: list[str]) -> list[str]:
    """What one belief per human buys over one shared belief: IPL-G against ipl-g-shared on the same
    runs of every task with several humans, split by whether the humans' intentions agree."""
    if "other_intentions" not in df:
        return []
    several = df[df.other_intentions.apply(lambda v: isinstance(v, list) and len(v) > 0)]
    lines = ["## Several humans: one belief each (IPL-G) vs one shared belief (ipl-g-shared)", "",
             "Paired runs of the tasks with several humans; 'agree': every human has the same intention "
             "(a shared belief is then right for all), 'differ': it is wrong for some. Cost: T(goal), a "
             "failure counted as the time limit (Wilcoxon p); near-miss rates with McNemar's p.", "",
             "| task | setting | humans' intentions | pairs | IPL-G cost [s] | shared cost [s] | p | IPL-G near-miss | shared near-miss | p |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for cell in cells:
        if cell[0] not in set(several.scenario):
            continue
        for st in ("safe", "unsafe"):
            pairs = _paired(several, cell, st, "ipl-g", "ipl-g-shared")
            agree = pairs.apply(lambda r: all(i == r.intention_a for i in r.other_intentions_a), axis=1)
            for label, sel in (("agree", pairs[agree]), ("differ", pairs[~agree])):
                if len(sel) < 2:
                    continue
                ca, cb = paired_costs(sel)
                lines.append(f"| {_task(cell, humans)} | {st} | {label} | {len(sel)} | {ca.mean():.2f} | {cb.mean():.2f} | "
                             f"{wilcoxon_p(sel):.2g} | {sel.near_miss_a.astype(bool).mean():.3f} | "
                             f"{sel.near_miss_b.astype(bool).mean():.3f} | {near_miss_p(sel):.2g} |")
    return lines + [""]
