"""The scenarios as Gymnasium environments (:class:`IntentionEnv`; spaces, reward and ends in
:mod:`.intention_env`). Importing this package registers one id per shipped scenario::

    import gymnasium
    import sumo_ipl.envs  # registers sumo_ipl/intersection-v0, sumo_ipl/lane_merge-v0, sumo_ipl/lane_switch-v0

    env = gymnasium.make("sumo_ipl/intersection-v0")  # or, without the import: "sumo_ipl.envs:sumo_ipl/intersection-v0"

(Gymnasium 1.x no longer loads environments from package entry points, hence the import.) A scenario
of your own: ``IntentionEnv(scenario="path/to/NAME.scenario.toml")``, or the same keyword to ``make``.
"""

from gymnasium.envs.registration import register, registry

from .intention_env import ACTION_NAMES, OBSERVATION, SHIPPED, IntentionEnv, PlannerPolicy

__all__ = ["ACTION_NAMES", "ENV_IDS", "OBSERVATION", "IntentionEnv", "PlannerPolicy"]

#: The registered ids, one per shipped scenario.
ENV_IDS = tuple(f"sumo_ipl/{name}-v0" for name in SHIPPED)

for _name, _id in zip(SHIPPED, ENV_IDS):
    if _id not in registry:  # (importing twice, e.g. after importlib.reload, registers once)
        register(id=_id, entry_point="sumo_ipl.envs.intention_env:IntentionEnv",
                 kwargs={"scenario": _name})
