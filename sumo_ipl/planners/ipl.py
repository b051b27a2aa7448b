"""The intention POMDP-lite planner (section 3.3) with guided exploration (section 3.4), and its baselines.

One planner, its settings registered by name (:mod:`.registry`):

- ``ipl-g``: eq. (5), the bonus weighted by the learned safe probability p_G(x, a_R);
- ``ipl``: eq. (4), p_G = 1;
- ``myopic``: beta = 0, no bonus: the mean MDP of the current belief;
- ``oracle-myopic``: myopic with the belief fixed to the true intention (a control, not a planner a
  car could have): what knowing the intention is worth, the bound on what exploring can gain;
- ``prior-myopic``: myopic whose belief never leaves the prior (a control): what *updating* the belief
  is worth to a planner whose human model already conditions on the human's last k actions -- the
  look-ahead branches on the human's answer, so a visible answer is used whatever the belief says;
- ``ipl-g-shared``: IPL-G with one belief for all humans (the ablation of one belief per human; with
  one human it is ``ipl-g``).

With several humans every human has its own belief and its own look-ahead, combined as the class
docstring says.

At each decision the planner updates its belief over the intention from the human's last realised
acceleration (Bayes' rule with the policy table, :mod:`.belief`), solves the mean MDP of that belief
by a fixed look-ahead (:mod:`.search`) in its own model of the world (:mod:`.model`), and reports the
belief, the bonus and p_G of its choice for the trace.

The tables (the policy table is the planner's model of the human, the safe table gives p_G) are read at
``reset`` from ``<scenario.models_dir>/<scenario>.{policy,safe}.npz`` unless given.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError, ModelError, SimulationError
from ..intention.tables import PolicyTable, SafeTable, cached, is_past, load_policy, load_safe, model_paths, role_index
from ..world.scenario import Scenario
from ..world.state import (SPEED_ACTIONS, SWITCH_CLAIM_MPS2, Observation, RobotAction, follow_accel_cap_mps2,
                           human_column)
from .base import Decision, Planner
from .belief import IntentionBelief, observed_likelihood
from .model import CROSSING, MERGE, ConflictModel, Reward, crossing_overlap_s, stops_before_zone, switch_remaining_s
from .search import PairModels, SearchConfig, SearchModel, TableIndex, batchable, search

#: Bonus weight beta of eqs. (4)/(5). The paper picks it by a sweep for the best IPL result; 10 already
#: makes IPL forgo a safe immediate lane switch to keep collecting bonus, 1 keeps the goal worth it.
DEFAULT_BETA = 1.0

_SWITCHES = (RobotAction.SWITCH_LEFT, RobotAction.SWITCH_RIGHT)
#: A decision is doomed when even its best action's Q is at most this share of -collision: a collision
#: more likely than not in the model whatever the ego does (the other rewards are tens at most).
DOOMED_Q = -0.5


@dataclass
class _Human:
    """One human as the planner tracks it: its (ego, human) pair view of the scenario, the tables that
    model it, its belief, and the cell it acted in at the last decision (for the next update)."""

    scenario: Scenario
    policy: PolicyTable
    index: TableIndex
    model: SearchModel
    guide: np.ndarray  # (n_states, n_actions): p_G of every action of the planner's action set
    belief: IntentionBelief
    probs: np.ndarray  # (cell, intention, class)
    batch: int = 0  # the first human whose pair this one's is searched with (same conflict kind and bins)
    prev_cell: int | None = None
    prev_v_h: float = 0.0
    prev_held: bool = False  # held back by the car ahead of it over the period that starts at prev_cell


class IntentionPlanner(Planner):
    """IPL-G / IPL / myopic: one implementation, settings ``beta`` and ``guided``.

    ``policy``/``safe`` give the tables directly (else they are loaded at reset from ``models_dir``,
    default the scenario's ``models_dir``). ``guided=False`` is p_G = 1 (the safe table is not needed).

    **Several humans** (``Scenario.pairs``) each get their own belief, updated from their own actions
    with their own tables, and their own look-ahead of the (ego, that human) mean MDP; the pairs of one
    conflict kind share one :func:`~.search.search` call (the same numbers as searched apart). What is
    assumed: each human answers the ego only (not the other humans), so given the ego's plan the humans
    are independent and the conflicts factor. The exact joint look-ahead would cost 3^(k N) human
    branches per level; the factored one costs N pair trees. Per human i, Q_i = R_i +
    B_i with B_i the exploration part (eq. 5) and R_i the rest (time, goal, collision). Each R_i is the
    value of a world that holds only human i; the ego has to get past all of them, so the world with
    all of them is worth at most every R_i, and the planner takes the tightest, Q = min_i R_i + sum_i
    B_i: exact when one conflict binds (a collision with any human is a collision), and the information
    about each human adds up, as beliefs of independent humans do. With one human it is eq. 5 itself.
    A human whose colliding point the ego has passed no longer constrains it and is left out.

    ``shared_belief=True`` is the ablation of that: one belief for all humans, updated from every
    human's actions (as if they all had the same intention) -- what one belief per human buys over one.
    """

    name = "ipl-g"
    keeps_gap = True

    def __init__(self, *, beta: float = DEFAULT_BETA, guided: bool = True, policy: PolicyTable | None = None,
                 safe: SafeTable | None = None, models_dir: str | Path | None = None,
                 config: SearchConfig = SearchConfig(), reward: Reward = Reward(), name: str | None = None,
                 oracle: bool = False, shared_belief: bool = False, learns: bool = True):
        if not (np.isfinite(beta) and beta >= 0):
            raise InputError(f"beta = {beta} must be a finite number >= 0")
        if not config.level_decisions or any(int(m) != m or m < 1 for m in config.level_decisions):
            raise InputError(f"level_decisions {config.level_decisions} must be positive whole numbers")
        if not 0 < config.gamma < 1:
            raise InputError(f"gamma = {config.gamma} must be in (0, 1)")
        for field, value in (("bonus_levels", config.bonus_levels), ("human_levels", config.human_levels)):
            if value is not None and (not isinstance(value, int) or isinstance(value, bool) or value < 0):
                raise InputError(f"{field} = {value!r} must be a whole number >= 0 (or None: every level)")
        if oracle and beta != 0:
            raise InputError("an oracle knows the intention: it has nothing to explore; use beta = 0")
        if not learns and beta != 0:
            raise InputError("a planner that never updates its belief has nothing to explore for; use beta = 0")
        if oracle and shared_belief:
            raise InputError("an oracle knows every human's intention: it has no belief to share")
        self.beta, self.guided, self.oracle, self.shared_belief = float(beta), guided, oracle, shared_belief
        self.learns = learns and not oracle  # an oracle's belief is the truth: it never updates either
        self.policy, self.safe, self.models_dir = policy, safe, models_dir
        self.config, self.reward = config, reward
        self.name = name or ("myopic" if beta == 0 else "ipl-g" if guided else "ipl")

    # -- episode ------------------------------------------------------------------------------
    def reset(self, scenario: Scenario, rng: np.random.Generator) -> None:
        super().reset(scenario, rng)
        self.humans_ = [self._track(pair) for pair in scenario.pairs]
        if self.shared_belief:
            for h in self.humans_[1:]:
                if h.policy.intentions != self.humans_[0].policy.intentions:
                    raise ModelError(f"the humans of {scenario.name} have models of different intentions; "
                                     "one belief cannot be shared between them")
                h.belief = self.humans_[0].belief  # the same object: every human's update moves it
        self._merge_bands = {}  # merge pair -> [(other merge human, its offset, zone entries and band)]
        if len(self.humans_) > 1 and not scenario.lane_switch:  # waiting for one must not block another
            cms = [h.model.cm for h in self.humans_]
            s = [v.conflict.s_ego_m for v in scenario.pairs]
            for i, h in enumerate(self.humans_):
                others = [j for j in range(len(cms)) if j != i]
                h.model = dataclasses.replace(h.model, cm=cms[i].blocking([cms[j] for j in others],
                                                                          [s[i] - s[j] for j in others]))
                if cms[i].kind == MERGE:  # another human of the merge, in this pair's distances (d_R here =
                    # d_R there + offset): its zone entries, the ego's and its own, and its gap band
                    self._merge_bands[i] = [(j, s[i] - s[j], s[i] - s[j] + cms[j].ego_front_m,
                                             s[i] - s[j] + cms[j].human_front_m, cms[j].gap_ahead_m,
                                             cms[j].gap_behind_m) for j in others if cms[j].kind == MERGE]
        for i, h in enumerate(self.humans_):
            h.batch = next(j for j in range(i + 1) if batchable(self.humans_[j].model, h.model))
        self._batches: dict[tuple[int, ...], PairModels] = {}
        for first in dict.fromkeys(h.batch for h in self.humans_):  # built here, not in the first decision
            self._batch(tuple(i for i, h in enumerate(self.humans_) if h.batch == first))

    def _track(self, sc: Scenario) -> _Human:
        policy, safe = self._tables(sc)
        if safe is not None and safe.bins != policy.bins:
            raise ModelError(f"the safe table and the policy table of {sc.name} use different bins; "
                             "retrain both with `sumo-ipl train`")
        acts = self.actions()
        if safe is None:
            guide = np.ones((policy.bins.n_states, len(acts)))
        else:
            guide = np.stack([safe.p_safe[:, safe.action_index(a)] for a in acts], axis=1)
        index = TableIndex.from_bins(policy.bins)
        probs = np.ascontiguousarray(policy.probs.transpose(1, 0, 2))  # (cell, intention, class)
        band = policy.bins.accel_mps2
        if not (sc.ego.accel_mps2 > band[-1] and -sc.ego.decel_mps2 < band[0]):
            raise ModelError(f"the ego's vType {sc.ego.vtype!r} (accel {sc.ego.accel_mps2}, decel {sc.ego.decel_mps2} "
                             f"m/s^2) cannot be told from 'keep' by the model's acceleration bins {list(band)}; give "
                             "it an accel and decel beyond them")
        if sc.lane_switch and not SWITCH_CLAIM_MPS2 > band[-1]:
            raise ModelError(f"the model's acceleration bins {list(band)} put a lane switch's history entry, "
                             f"{SWITCH_CLAIM_MPS2} m/s^2 (a claim), into 'keep'; retrain with the default bins")
        model = SearchModel(ConflictModel.from_scenario(sc), index, probs,
                            guide[:, [acts.index(a) for a in SPEED_ACTIONS]], policy.past_probs,
                            policy.class_accel_mps2, self.reward, self.config, self.beta,
                            None if sc.goal_switch is None else guide[:, acts.index(sc.goal_switch)])
        return _Human(sc, policy, index, model, guide, self._belief(policy), probs)

    def _belief(self, policy: PolicyTable, intention: str | None = None) -> IntentionBelief:
        if intention is None:
            return IntentionBelief(policy.intentions, likelihood_floor=self.config.likelihood_floor,
                                   belief_floor=self.config.belief_floor)
        prior = np.array([1.0 if i == intention else 0.0 for i in policy.intentions])
        return IntentionBelief(policy.intentions, prior=prior, likelihood_floor=self.config.likelihood_floor,
                               belief_floor=0.0)

    @property
    def belief_(self) -> IntentionBelief:
        """The first human's belief (the only one with one human)."""
        return self.humans_[0].belief

    def reveal(self, *intentions: str) -> None:
        if self.oracle:
            if len(intentions) != len(self.humans_):
                raise InputError(f"the oracle was told {len(intentions)} intentions for {len(self.humans_)} humans")
            for h, intention in zip(self.humans_, intentions):
                h.belief = self._belief(h.policy, intention)

    def _tables(self, sc: Scenario) -> tuple[PolicyTable, SafeTable | None]:
        need_safe = self.guided and self.beta > 0
        models = Path(self.models_dir) if self.models_dir is not None else sc.models_dir
        policy_path, safe_path = model_paths(models, sc.model_name)
        policy = self.policy or cached(policy_path, load_policy)  # read and validated once per process
        safe = (self.safe or cached(safe_path, load_safe)) if need_safe else None
        return policy, safe

    # -- decisions ----------------------------------------------------------------------------
    def _views(self, obs: Observation) -> tuple[Observation, ...]:
        if len(obs.pairs) != len(self.humans_):
            raise SimulationError(f"the observation holds {len(obs.pairs)} humans, the scenario "
                                  f"{self.scenario.name} {len(self.humans_)}; observe every human of the scenario")
        return obs.pairs

    def observe(self, obs: Observation) -> np.ndarray:
        """Bayes' rule for every human from its acceleration over the last period (the newest history
        entry of its view), with the likelihood of the cell it acted in; returns the first one's belief."""
        for h, o in zip(self.humans_, self._views(obs)):
            bins = h.policy.bins
            # no update from a period the human acted in past the point, or held back by the car ahead of it
            # (it could not have accelerated: following shows no intention): the intention did not show there
            if h.prev_cell is not None and not h.prev_held and o.history and self.learns:
                seen = int(bins.accel_bin(o.history[-1][1]))
                h.belief.update(observed_likelihood(h.probs[h.prev_cell], seen, h.prev_v_h,
                                                    h.scenario.human.max_speed_mps,
                                                    h.scenario.decision_period_s, bins.accel_mps2))
            past = bool(is_past(o.d_h_m, o.d_r_m))
            h.prev_cell = None if past else h.index.cell(o.d_h_m, o.d_r_m, o.v_h_mps, o.v_r_mps,
                                                         bins.padded_history(o.history))
            h.prev_v_h = o.v_h_mps
            car = h.scenario.human
            h.prev_held = bool(np.isfinite(o.human_leader_gap_m) and follow_accel_cap_mps2(
                o.human_leader_gap_m, o.v_h_mps, o.human_leader_speed_mps, h.scenario.step_length_s,
                car.decel_mps2, car.emergency_decel_mps2) <= bins.accel_mps2[-1])
        return self.belief_.probs

    def _constraining(self, obs: Observation) -> list[int]:
        """The humans whose colliding point the ego has not yet passed (the first one if none is left)."""
        live = [i for i, (h, o) in enumerate(zip(self.humans_, obs.pairs))
                if not h.scenario.at_goal(o.d_r_m, o.ego_lane_index)]
        return live or [0]

    def q_values(self, obs: Observation) -> tuple[dict[RobotAction, float], dict]:
        """Q of every action of :meth:`actions` at ``obs`` under the current beliefs (no update):
        Q = min_i R_i + sum_i B_i over the constraining humans (class docstring)."""
        live = self._constraining(obs)
        groups: dict[int, list[int]] = {}
        for i in live:
            groups.setdefault(self.humans_[i].batch, []).append(i)
        results = {}
        for idx in groups.values():
            res = self._search(obs, tuple(idx))
            results |= {i: (res, p) for p, i in enumerate(idx)}
        rows = [results[i] for i in live]  # in the humans' order
        q_b = np.array([res.q_speed[p] for res, p in rows])
        explore = np.array([res.bonus_value_speed[p] for res, p in rows])
        r_b = np.array([res.r_b_speed[p] for res, p in rows])
        q_sw = np.array([res.q_switch[p] for res, p in rows])
        explore_sw = np.array([res.bonus_value_switch[p] for res, p in rows])
        r_b_sw = float(sum(res.r_b_switch[p] for res, p in rows))
        nodes = sum(int(res.nodes[p]) for res, p in rows)
        # with one human its own Q (not (Q - B) + B, which may differ in the last bit)
        q_speed = np.min(q_b - explore, axis=0) + np.sum(explore, axis=0) if len(rows) > 1 else q_b[0]
        bonus_value_speed, r_b_speed = np.sum(explore, axis=0), np.sum(r_b, axis=0)
        q = {a: float(q_speed[j]) for j, a in enumerate(SPEED_ACTIONS)}
        bonus_value = {a: float(bonus_value_speed[j]) for j, a in enumerate(SPEED_ACTIONS)}
        bonus = {a: float(r_b_speed[j]) for j, a in enumerate(SPEED_ACTIONS)}
        if self.scenario.lane_switch:
            goal_switch = self.scenario.goal_switch
            # the min over the humans of Q without the bonus, plus every bonus (as for the speed actions)
            q_goal = np.min(q_sw - explore_sw) + np.sum(explore_sw) if len(rows) > 1 else q_sw[0]
            for a in _SWITCHES:  # the other direction leaves the road: never chosen
                goal = a is goal_switch
                q[a] = float(q_goal) if goal else -np.inf
                bonus_value[a], bonus[a] = (float(np.sum(explore_sw)), r_b_sw) if goal else (0.0, 0.0)
        return q, {"bonus_value": bonus_value, "r_b": bonus, "nodes": nodes}

    def _batch(self, idx: tuple[int, ...]) -> PairModels:
        """The pairs ``idx`` (of one batch) stacked for one search; each set once per episode (a set
        shrinks when the ego passes a human's point)."""
        if idx not in self._batches:
            self._batches[idx] = PairModels.of([self.humans_[i].model for i in idx])
        return self._batches[idx]

    def _search(self, obs: Observation, idx: tuple[int, ...]):
        """One :func:`~.search.search` of the pairs ``idx`` (one batch) at ``obs``, each human in its role now
        (whether it follows a car ahead: what its predicted classes mean, :meth:`PairModels.in_roles`)."""
        views = [obs.pairs[i] for i in idx]
        hs = [self.humans_[i] for i in idx]
        model = self._batch(idx).in_roles(role_index([o.human_leader_gap_m for o in views]))
        return search(model, np.array([h.belief.probs for h in hs]),
                      [o.d_h_m for o in views], [o.d_r_m for o in views], [o.v_h_mps for o in views],
                      [o.v_r_mps for o in views],
                      [h.index.history_parts(h.policy.bins.padded_history(o.history)) for h, o in zip(hs, views)],
                      switch_remaining_s(obs.ego_lateral_m, obs.ego_lateral_speed_mps), obs.leader_gap_m,
                      obs.leader_speed_mps, self.block_windows(obs, idx), self.merge_others(obs, idx))

    def block_windows(self, obs: Observation, idx: tuple[int, ...]):
        """For the search of each pair of ``idx``: when every other human is in its zone (enter, leave)
        [s] from now, at its current speed (:meth:`_zone_window_s`); None with one human (or in lane-switch)."""
        if not self.humans_[idx[0]].model.cm.block_lo_m:
            return None
        windows = [self._zone_window_s(o, h.model.cm) for o, h in zip(obs.pairs, self.humans_)]
        return [[w for j, w in enumerate(windows) if j != i] for i in idx]

    def merge_others(self, obs: Observation, idx: tuple[int, ...]):
        """For the search of each pair of ``idx`` at a merge: every other human of the merge as that pair's
        search sees it (:func:`~.search.search`'s ``merge_others``); None with one human or at another kind."""
        if not self._merge_bands.get(idx[0]):
            return None
        return [[(obs.pairs[j].d_h_m + offset, obs.pairs[j].v_h_mps, *band) for j, offset, *band in
                 self._merge_bands[i]] for i in idx]

    @staticmethod
    def _zone_window_s(o: Observation, cm: ConflictModel) -> tuple[float, float]:
        """When the human of view ``o`` is in its crossing zone at its current speed, (enter, leave) [s]
        from now: (inf, inf) once it has left it or while it stands before it, (0, inf) while it stands in
        it. A policy-driven human does not stop for a car standing in its way (it keeps a gap to its
        leader only, never to the ego), so there is no "it would stop" exemption."""
        if o.d_h_m + cm.human_back_m <= 0:
            return np.inf, np.inf
        if o.v_h_mps < 1e-3:
            return (0.0, np.inf) if o.d_h_m < cm.human_front_m else (np.inf, np.inf)
        return max(o.d_h_m - cm.human_front_m, 0.0) / o.v_h_mps, (o.d_h_m + cm.human_back_m) / o.v_h_mps

    def _doomed(self, obs: Observation) -> RobotAction | None:
        """Every action is more likely than not a collision in the model (Q <= DOOMED_Q * collision): at a
        crossing the ego can no longer stop before, accelerate or brake, whichever keeps both cars in the
        zones for less time (:func:`~.model.crossing_overlap_s`, summed over the humans still to pass; a
        tie goes). The discounted collision cost alone would always brake, which collides a decision
        later and so scores better (docs/planners.md, "A doomed decision"). None elsewhere."""
        pairs = [(self.humans_[i].model.cm, obs.pairs[i]) for i in self._constraining(obs)]
        if any(cm.kind != CROSSING for cm, _ in pairs) or all(
                o.d_r_m <= -cm.ego_back_m or stops_before_zone(cm, o.d_r_m, o.v_r_mps) for cm, o in pairs):
            return None
        go, brake = (sum(float(crossing_overlap_s(cm, o.d_h_m, o.d_r_m, o.v_h_mps, o.v_r_mps, accelerate))
                         for cm, o in pairs) for accelerate in (True, False))
        return RobotAction.ACCELERATE if go <= brake else RobotAction.DECELERATE

    def choose(self, obs: Observation, q: dict[RobotAction, float]) -> RobotAction:
        """The action :meth:`plan` takes given Q (:meth:`q_values`): the first of the maximal ones in action
        order (deterministic), or in a doomed decision :meth:`_doomed`'s."""
        best = max(self.actions(), key=lambda a: q[a])
        if q[best] <= DOOMED_Q * self.reward.collision:
            best = self._doomed(obs) or best
        return best

    def plan(self, obs: Observation) -> Decision:
        self.observe(obs)
        q, extra = self.q_values(obs)
        best = self.choose(obs, q)
        col = self.actions().index(best)
        (belief, p_g), *further = [
            (h.belief.p("conservative"), float(h.guide[int(h.index.state_code(o.d_h_m, o.d_r_m, o.v_h_mps, o.v_r_mps)), col]))
            for h, o in zip(self.humans_, obs.pairs)]
        info = {"belief_conservative": belief, "bonus": float(extra["r_b"][best]), "p_G": p_g,
                "q_value": float(q[best]), "exploration_value": float(extra["bonus_value"][best]),
                "search_nodes": float(extra["nodes"])}
        for i, (b, p) in enumerate(further, start=1):  # further humans' columns: belief_conservative_human2, ...
            info[human_column("belief_conservative", i)], info[human_column("p_G", i)] = b, p
        return Decision(best, info)


def variant(name: str, **settings) -> "functools.partial[IntentionPlanner]":
    """The factory of one named setting of :class:`IntentionPlanner` (``ipl-g``: ``guided=True``; the
    table in :mod:`.registry`): keyword parameters given to it override the setting's."""
    return functools.partial(IntentionPlanner, name=name, **settings)
