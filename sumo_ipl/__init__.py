"""sumo-ipl: a SUMO co-simulation of intention-aware driving (Chen, Hsu, Lee, WAFR 2018).

The Python API in four names, loaded on first use (so ``import sumo_ipl`` and ``sumo-ipl --help`` stay
fast)::

    import sumo_ipl
    sc = sumo_ipl.load_scenario("networks/intersection.net.xml")
    ep = sumo_ipl.run_episode(sc, sumo_ipl.make_planner("ipl-g"), sumo_ipl.make_human("table"), seed=1)

The package's floors and what each part holds: docs/architecture.md.
"""

from importlib import import_module

#: public name -> (module, attribute)
_API = {
    "load_scenario": ("sumo_ipl.world.scenario", "load"),
    "run_episode": ("sumo_ipl.cosim", "run_episode"),
    "make_planner": ("sumo_ipl.planners", "make_planner"),
    "make_human": ("sumo_ipl.humans", "make_human"),
    "attach": ("sumo_ipl.cosim.attach", "attach"),
}
__all__ = list(_API)


def __getattr__(name: str):
    if name not in _API:
        raise AttributeError(f"module 'sumo_ipl' has no attribute {name!r}")
    module, attribute = _API[name]
    return getattr(import_module(module), attribute)
