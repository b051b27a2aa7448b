"""The intention POMDP-lite planner (section 3.3) with guided exploration (section 3.4), and its baselines.

One planner, three settings, registered by name:

- ``ipl-g``: eq. (5), the bonus weighted by the learned safe probability p_G(x, a_R);
- ``ipl``: eq. (4), p_G = 1;
- ``myopic``: beta = 0, no bonus: the mean MDP of the current belief;
- ``oracle-myopic``: myopic with the belief fixed to the true intention (a control, not a planner a
  car could have): what knowing the intention is worth, the bound on what exploring can gain.

At each decision the planner updates its belief over the intention from the human's last realised
acceleration (Bayes' rule with the policy table, :mod:`.belief`), solves the mean MDP of that belief
by a fixed look-ahead (:mod:`.search`) in its own model of the world (:mod:`.model`), and reports the
belief, the bonus and p_G of its choice for the trace.

The tables (the policy table is the planner's model of the human, the safe table gives p_G) are read at
``reset`` from ``models/<scenario>.{policy,safe}.npz`` next to the scenario's network unless given.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError, ModelError
from ..human.tables import (PolicyTable, SafeTable, default_models_dir, is_past, load_policy, load_safe,
                            model_paths)
from ..scenario import Scenario
from ..world import SPEED_ACTIONS, Observation, RobotAction
from .base import Decision, Planner, register_planner
from .belief import IntentionBelief, observed_likelihood
from .model import ConflictModel, Reward, switch_time_left_s
from .search import SearchConfig, SearchModel, TableIndex, search

#: Bonus weight beta of eqs. (4)/(5). The paper picks it by a sweep for the best IPL result; 10 already
#: makes IPL forgo a safe immediate lane switch to keep collecting bonus, 1 keeps the goal worth it.
DEFAULT_BETA = 1.0

_SWITCHES = (RobotAction.SWITCH_LEFT, RobotAction.SWITCH_RIGHT)


class IntentionPlanner(Planner):
    """IPL-G / IPL / myopic: one implementation, settings ``beta`` and ``guided``.

    ``policy``/``safe`` give the tables directly (else they are loaded at reset from ``models_dir``,
    default ``<network dir>/../models``). ``guided=False`` is p_G = 1 (the safe table is not needed).
    """

    name = "ipl-g"

    def __init__(self, *, beta: float = DEFAULT_BETA, guided: bool = True, policy: PolicyTable | None = None,
                 safe: SafeTable | None = None, models_dir: str | Path | None = None,
                 config: SearchConfig = SearchConfig(), reward: Reward = Reward(), name: str | None = None,
                 oracle: bool = False):
        if not (np.isfinite(beta) and beta >= 0):
            raise InputError(f"beta = {beta} must be a finite number >= 0")
        if not config.level_decisions or any(int(m) != m or m < 1 for m in config.level_decisions):
            raise InputError(f"level_decisions {config.level_decisions} must be positive whole numbers")
        if not 0 < config.gamma < 1:
            raise InputError(f"gamma = {config.gamma} must be in (0, 1)")
        if oracle and beta != 0:
            raise InputError("an oracle knows the intention: it has nothing to explore; use beta = 0")
        self.beta, self.guided, self.oracle = float(beta), guided, oracle
        self.policy, self.safe, self.models_dir = policy, safe, models_dir
        self.config, self.reward = config, reward
        self.name = name or ("myopic" if beta == 0 else "ipl-g" if guided else "ipl")

    # -- episode ------------------------------------------------------------------------------
    def reset(self, scenario: Scenario, rng: np.random.Generator) -> None:
        super().reset(scenario, rng)
        policy, safe = self._tables(scenario)
        if safe is not None and safe.bins != policy.bins:
            raise ModelError(f"the safe table and the policy table of {scenario.name} use different bins; "
                             "retrain both with `sumo-ipl train`")
        self.policy_ = policy
        self.index_ = TableIndex.from_bins(policy.bins)
        self.cm_ = ConflictModel.from_scenario(scenario)
        n_states = policy.bins.n_states
        if safe is None:
            guide = np.ones((n_states, len(self.actions())))
        else:
            p = safe.p_safe
            guide = np.stack([p[:, safe.action_index(a)] for a in self.actions()], axis=1)
        self.guide_ = guide
        self.belief_ = IntentionBelief(policy.intentions, likelihood_floor=self.config.likelihood_floor,
                                       belief_floor=self.config.belief_floor)
        self.i_conservative_ = policy.intention_index("conservative")
        self.probs_ = np.ascontiguousarray(policy.probs.transpose(1, 0, 2))  # (cell, intention, class)
        self.prev_cell_ = None

    def reveal(self, intention: str) -> None:
        if self.oracle:
            probs = np.array([1.0 if i == intention else 0.0 for i in self.policy_.intentions])
            self.belief_ = IntentionBelief(self.policy_.intentions, prior=probs,
                                           likelihood_floor=self.config.likelihood_floor, belief_floor=0.0)

    def _tables(self, sc: Scenario) -> tuple[PolicyTable, SafeTable | None]:
        need_safe = self.guided and self.beta > 0
        models = Path(self.models_dir) if self.models_dir is not None else default_models_dir(sc.network_path)
        policy_path, safe_path = model_paths(models, sc.name)
        cache = getattr(self, "_cache", {})
        key = (str(policy_path), str(safe_path), need_safe)

        def stamp(p: Path):
            return p.stat().st_mtime_ns if p.is_file() else None

        policy = self.policy
        safe = self.safe if need_safe else None
        if policy is None or (need_safe and safe is None):
            stamps = (stamp(policy_path), stamp(safe_path))
            if key in cache and cache[key][0] == stamps:
                loaded_policy, loaded_safe = cache[key][1]
            else:
                loaded_policy = load_policy(policy_path) if policy is None else None
                loaded_safe = load_safe(safe_path) if need_safe and safe is None else None
                cache[key] = (stamps, (loaded_policy, loaded_safe))
                self._cache = cache
            policy = policy or loaded_policy
            safe = safe if safe is not None or not need_safe else loaded_safe
        return policy, safe

    # -- decisions ----------------------------------------------------------------------------
    def _search_model(self, obs: Observation) -> SearchModel:
        acts = self.actions()
        guide_speed = self.guide_[:, [acts.index(a) for a in SPEED_ACTIONS]]
        return SearchModel(self.cm_, self.index_, self.probs_, guide_speed, self.policy_.past_probs, self.reward,
                           self.config, self.beta)

    def _goal_switch(self, obs: Observation) -> RobotAction:
        return RobotAction.SWITCH_LEFT if obs.ego_lane_index < self.scenario.target_lane_index \
            else RobotAction.SWITCH_RIGHT

    def observe(self, obs: Observation) -> np.ndarray:
        """Bayes' rule from the human's acceleration over the last period (the newest history entry),
        with the likelihood of the cell the human acted in; returns the belief."""
        bins = self.policy_.bins
        # no update from a period the human acted in past the point: the intention no longer shows there
        if self.prev_cell_ is not None and obs.history and not self.oracle:
            seen = int(bins.accel_bin(obs.history[-1][1]))
            self.belief_.update(observed_likelihood(self.probs_[self.prev_cell_], seen, self.prev_v_h_,
                                                    self.scenario.human.max_speed_mps,
                                                    self.scenario.decision_period_s, bins.accel_mps2))
        hist = bins.padded_history(obs.history)
        past = bool(is_past(obs.d_h_m, obs.d_r_m))
        self.prev_cell_ = None if past else int(bins.cell(obs.d_h_m, obs.d_r_m, obs.v_h_mps, obs.v_r_mps, hist))
        self.prev_v_h_ = obs.v_h_mps
        return self.belief_.probs

    def q_values(self, obs: Observation) -> tuple[dict[RobotAction, float], dict]:
        """Q of every action of :meth:`actions` at ``obs`` under the current belief (no update)."""
        hist = self.policy_.bins.padded_history(obs.history)
        res = search(self._search_model(obs), self.belief_.probs, obs.d_h_m, obs.d_r_m, obs.v_h_mps,
                     obs.v_r_mps, self.index_.history_parts(hist), switch_time_left_s(obs.ego_lateral_m))
        q = {a: float(res.q_speed[i]) for i, a in enumerate(SPEED_ACTIONS)}
        bonus_value = {a: float(res.bonus_value_speed[i]) for i, a in enumerate(SPEED_ACTIONS)}
        r_b = {a: float(res.r_b_speed[i]) for i, a in enumerate(SPEED_ACTIONS)}
        if self.scenario.lane_switch:
            goal_switch = self._goal_switch(obs)
            for a in _SWITCHES:  # the other direction leaves the road: never chosen
                q[a] = res.q_switch if a is goal_switch else -np.inf
                bonus_value[a] = r_b[a] = 0.0  # the switch ends the episode: nothing more to learn
        return q, {"bonus_value": bonus_value, "r_b": r_b, "nodes": res.nodes}

    def plan(self, obs: Observation) -> Decision:
        self.observe(obs)
        q, extra = self.q_values(obs)
        acts = self.actions()
        best = max(acts, key=lambda a: q[a])  # first of the maximal ones in action order: deterministic
        state = int(self.index_.state_code(obs.d_h_m, obs.d_r_m, obs.v_h_mps, obs.v_r_mps))
        return Decision(best, {
            "belief_conservative": float(self.belief_.probs[self.i_conservative_]),
            "bonus": float(extra["r_b"][best]),
            "p_G": float(self.guide_[state, acts.index(best)]),
            "q_value": float(q[best]),
            "exploration_value": float(extra["bonus_value"][best]),
            "search_nodes": float(extra["nodes"]),
        })


def _factory(name: str, **defaults):
    def make(**kwargs) -> IntentionPlanner:
        return IntentionPlanner(**{**defaults, **kwargs, "name": kwargs.get("name", name)})
    make.__name__ = f"make_{name.replace('-', '_')}"
    return make


register_planner("ipl-g", _factory("ipl-g", guided=True))
register_planner("ipl", _factory("ipl", guided=False))
register_planner("myopic", _factory("myopic", beta=0.0))
register_planner("oracle-myopic", _factory("oracle-myopic", beta=0.0, oracle=True))
