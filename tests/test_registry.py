"""The registries of planners and human drivers: one table per kind, a name given twice refused,
``heuristic-K`` parsed in one place, ``make_planner`` and ``make_human`` alike."""

from __future__ import annotations

import pytest

from sumo_ipl.errors import InputError, RegistryError
from sumo_ipl.humans import HUMANS, HumanDriver, make_human, register_human
from sumo_ipl.planners import PLANNERS, Planner, make_planner, register_planner
from sumo_ipl.planners.simple import GoPlanner, HeuristicPlanner
from sumo_ipl.registry import Entry, Family, Registry
from sumo_ipl.study.config import StudyConfig, explores


def test_every_registered_name_builds_what_it_names():
    for name in PLANNERS:
        p = make_planner(name)
        assert isinstance(p, Planner) and p.name == name
    for name in HUMANS:
        h = make_human(name)
        assert isinstance(h, HumanDriver) and h.name == name


def test_the_tables_keep_their_names_and_order():
    assert list(PLANNERS) == ["go", "yield", "oracle-rule", "heuristic", "ipl-g", "ipl", "myopic",
                              "oracle-myopic", "prior-myopic", "ipl-g-shared"]
    assert list(HUMANS) == ["sumo", "constant", "table", "gp", "participant"]
    assert "ipl-g" in PLANNERS and "table" in HUMANS and "heuristic-2" not in PLANNERS  # numbered: not a key
    assert all(PLANNERS[n].about for n in PLANNERS) and all(HUMANS[n].about for n in HUMANS)


def test_traits_say_which_planners_explore_know_the_answer_or_read_models():
    assert PLANNERS.having("explores") == ("ipl-g", "ipl", "ipl-g-shared")
    assert PLANNERS.having("oracle") == ("oracle-rule", "oracle-myopic")
    assert set(PLANNERS.having("needs_models")) == {"ipl-g", "ipl", "myopic", "oracle-myopic", "prior-myopic",
                                                   "ipl-g-shared"}
    assert all(make_planner(n).oracle for n in PLANNERS.having("oracle") if n != "oracle-rule")
    assert HUMANS.having("needs_models") == ("table", "gp")
    assert not PLANNERS.has("heuristic-3", "explores")  # a numbered name has its base's traits
    with pytest.raises(RegistryError, match="no trait 'explore'"):
        PLANNERS.has("ipl", "explore")


def test_a_study_gives_beta_to_the_planners_that_explore():
    names = ("myopic", "heuristic", "heuristic-2", "ipl", "ipl-g", "nobody")
    assert [p for p in names if explores(p)] == ["ipl", "ipl-g"]
    cfg = StudyConfig("s", networks_dir=None, scenarios=("x",), planners=("myopic", "heuristic-2"))
    assert not cfg.needs_beta
    assert StudyConfig("s", networks_dir=None, scenarios=("x",), planners=("ipl-g-shared",)).needs_beta


def test_heuristic_k_is_parsed_once_for_every_user():
    assert make_planner("heuristic-0").k == 0 and make_planner("heuristic-20").k == 20
    assert PLANNERS.resolve("heuristic-7") == (PLANNERS["heuristic"], {"k": 7})
    assert make_planner("heuristic").k == HeuristicPlanner().k  # the plain name: its default k
    for name, why in (("heuristic-999", "heuristic-999: K must be in 0..20 decisions"),
                      ("heuristic-21", "K must be in 0..20"),
                      ("heuristic-05", "without leading zeros"),
                      ("heuristic-x", "unknown planner 'heuristic-x'; choose one of go, heuristic, "),
                      ("heuristic-", "unknown planner"), ("heuristic--1", "unknown planner")):
        with pytest.raises(InputError, match=why):
            make_planner(name)
        assert not PLANNERS.knows(name)
    assert PLANNERS.knows("heuristic-3") and PLANNERS.knows("go") and not PLANNERS.knows("teleport")
    with pytest.raises(InputError, match="sets k itself"):
        make_planner("heuristic-2", k=3)
    assert "heuristic-K (K in 0..20)" in PLANNERS.choices()


def test_table_r_sets_the_table_humans_correlation():
    """``table-R``: the learned table human with its class draws' AR(1) correlation R / 100 instead of the
    one training fitted (``table``: None until reset), so that a study or a run can ask what that choice
    does (docs/human_model.md)."""
    assert make_human("table-0").correlation == 0.0 and make_human("table-60").correlation == 0.6
    assert make_human("table-80").correlation == 0.8 and make_human("table").correlation is None
    assert HUMANS.has("table-0", "needs_models") and HUMANS.knows("table-99") and "table-0" not in HUMANS
    for name, why in (("table-100", "R must be in 0..99"), ("table-08", "without leading zeros"),
                      ("table-x", "unknown human driver")):
        with pytest.raises(InputError, match=why):
            make_human(name)
    with pytest.raises(InputError, match="sets correlation itself"):
        make_human("table-5", correlation=0.1)
    assert "table-R (R in 0..99)" in HUMANS.choices()
    # what a numbered name makes carries it: an episode, its trace and its summary say which it was
    assert make_human("table-0").name == "table-0" and make_human("table").name == "table"
    assert make_planner("heuristic-3").name == "heuristic-3" and make_planner("heuristic").name == "heuristic"


def test_unknown_names_and_parameters_are_input_errors_naming_the_choices():
    with pytest.raises(InputError, match=r"unknown planner 'teleport'; choose one of go, heuristic, ipl"):
        make_planner("teleport")
    with pytest.raises(InputError, match=r"unknown human driver 'robot'; choose one of constant, gp, participant"):
        make_human("robot")
    with pytest.raises(InputError, match=r"planner 'go' does not take parameters \['beta'\]"):
        make_planner("go", beta=1.0)
    with pytest.raises(InputError, match=r"human driver 'sumo' does not take parameters \['noise'\]"):
        make_human("sumo", noise="aleatoric")


def test_make_planner_and_make_human_take_parameters_alike():
    assert make_planner("ipl", beta=4.0).beta == 4.0 and not make_planner("ipl").guided
    assert make_planner("myopic").beta == 0.0 and make_planner("oracle-myopic", name="mine").name == "mine"
    h = make_human("table", noise="aleatoric", correlation=0.5, models_dir="elsewhere")
    assert (h.noise, h.correlation, str(h.models_dir)) == ("aleatoric", 0.5, "elsewhere")
    assert make_human("table").noise == "predictive"
    assert make_human("gp", correlation=0.0).correlation == 0.0


def test_a_name_given_twice_is_refused():
    with pytest.raises(RegistryError, match="'go' is registered already"):
        register_planner("go", GoPlanner)
    with pytest.raises(RegistryError, match="'table' is registered already"):
        register_human("table", lambda: None)
    with pytest.raises(RegistryError, match="numbered name of heuristic-K"):
        register_planner("heuristic-3", GoPlanner)
    with pytest.raises(RegistryError, match="unknown trait"):
        register_planner("mine", GoPlanner, traits={"fast"})
    assert make_planner("go").name == "go" and "mine" not in PLANNERS  # nothing was replaced or added


def test_a_planner_of_your_own_is_registered_built_and_removed():
    class Cautious(GoPlanner):
        name = "cautious"

    register_planner("cautious", Cautious, "goes, carefully", traits={"explores"})
    try:
        assert isinstance(make_planner("cautious"), Cautious) and explores("cautious")
        assert PLANNERS["cautious"]().name == "cautious"  # an entry called is its factory
    finally:
        PLANNERS.unregister("cautious")
    assert "cautious" not in PLANNERS
    with pytest.raises(InputError, match="no planner 'cautious'"):
        PLANNERS.unregister("cautious")


def test_a_registry_of_any_kind():
    reg = Registry("tool", {"sharp": "cuts"}, [Entry("knife", dict, "a knife", {"sharp"}), Entry("spoon", list)],
                   [Family("knife", "size", 1, 3, letter="S", unit="cm")])
    assert list(reg) == ["knife", "spoon"] and len(reg) == 2 and reg.having("sharp") == ("knife",)
    assert reg.make("knife-2") == {"size": 2} and reg.make("spoon") == []
    assert reg.choices() == "knife, spoon (or knife-S (S in 1..3))"
    with pytest.raises(InputError, match="knife-4: S must be in 1..3 cm"):
        reg.make("knife-4")
    with pytest.raises(RegistryError):
        Registry("tool", {}, [Entry("a", dict), Entry("a", list)])
