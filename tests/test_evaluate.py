"""Choosing among candidate plans: S decides, unsafe plans never win while a safe one exists."""

import dataclasses
import math

import numpy as np
import pytest

from doffsim.demo.subjects import subject_from_name
from doffsim.errors import InvalidValueError
from doffsim.evaluate import TIERS, candidate_table, choose, choose_plan
from doffsim.execute.safety import ISO_TS_15066_LIMITS, REGIONS, SafetyReport
from doffsim.human.names import JOINTS
from doffsim.plan.plan import ROBOT_JOINTS, Plan
from doffsim.plan.scores import ExecutionChecks, Scores
from doffsim.validation import FrozenMap


def _safety(safe: bool) -> SafetyReport:
    force = {r: 100.0 if r == "face" and not safe else 0.0 for r in REGIONS}  # [N]
    return SafetyReport(FrozenMap(dict.fromkeys(REGIONS, 0.5)), FrozenMap(force),
                        ISO_TS_15066_LIMITS, 0.0, () if safe else ("face",))


def _plan(variant="transfer", S=1.0, safe=True, off=True, feasible=True):
    n = 3
    return Plan(task="goggles", variant=variant, subject=subject_from_name("p50-female"),
                stance=(0.9, 0.0, np.pi), tools={"left": "gripper", "right": "suction"},
                segment=0, times=np.arange(n) * 0.02, human_qpos=np.zeros((n, len(JOINTS))),
                robot_qpos=np.zeros((n, len(ROBOT_JOINTS))),
                scores=Scores(hands_to_face=0.0, effort_reba=0.0, effort_rula=0.0,
                              duration=0.04, manipulability=1.0 / S, score=S),
                safety=_safety(safe), checks=ExecutionChecks(off_body=off, robot_penetration=0.0),
                feasible=feasible)


def test_lowest_score_wins():
    plans = [_plan(S=2.0), _plan("support", S=1.0)]
    assert choose_plan(plans) == 1


def test_unsafe_plan_is_never_chosen_while_a_safe_one_exists():
    plans = [_plan(S=0.1, safe=False), _plan("support", S=5.0)]
    assert choose_plan(plans) == 1
    assert choose_plan([_plan(S=0.1, safe=False)]) == 0  # the only one: still reported


def test_a_plan_that_leaves_the_item_on_loses_to_one_that_takes_it_off():
    plans = [_plan(S=0.1, off=False), _plan("support", S=5.0)]
    assert choose_plan(plans) == 1


def test_an_infeasible_plan_loses_to_a_feasible_one_that_takes_the_item_off_safely():
    plans = [_plan(S=0.1, feasible=False), _plan("support", S=5.0)]
    assert choose_plan(plans) == 1
    # Infeasible everywhere: the safe plan that took the item off still wins.
    plans = [_plan(S=0.1, safe=False), _plan("support", S=5.0, feasible=False)]
    assert choose_plan(plans) == 1
    # A feasible plan that leaves the item on does not beat one that took it off.
    plans = [_plan(S=0.1, off=False), _plan("support", S=5.0, feasible=False)]
    assert choose_plan(plans) == 1


def test_operator_picks_from_a_listed_table():
    shown = []
    plans = [_plan(S=2.0), _plan("support", S=1.0)]
    assert choose_plan(plans, "ask", ask=lambda prompt: "0", show=shown.append) == 0
    assert "transfer" in shown[0] and "support" in shown[0]
    with pytest.raises(InvalidValueError, match="plan index 0-1"):
        choose_plan(plans, "ask", ask=lambda prompt: "7", show=shown.append)


def test_bad_choices():
    with pytest.raises(InvalidValueError, match="no candidate"):
        choose_plan([])
    with pytest.raises(InvalidValueError, match="best, ask"):
        choose_plan([_plan()], "random")
    assert "NO" in candidate_table([_plan(safe=False)])


def test_one_rule_chooses_by_tiers_then_rank():
    # The tiers: feasible and off safely, off safely, safe, any; the rank inside.
    assert [name for name, _ in TIERS] == ["feasible, took the item off safely",
                                         "took the item off safely", "safe", "any"]
    plans = [_plan(S=1.0, safe=False, off=False), _plan("support", S=9.0, off=False)]
    assert choose(plans, rank=lambda p: p.score) == 1  # the safe one, whatever its S
    assert choose(plans[:1], rank=lambda p: p.score) == 0  # the last tier keeps every plan
    tied = [_plan(S=2.0), _plan("support", S=2.0)]
    assert choose(tied, rank=lambda p: p.score) == 0  # ties: the first
    assert choose(tied, rank=lambda p: -tied.index(p)) == 1  # any rank the caller needs
    with pytest.raises(InvalidValueError, match="no candidates"):
        choose([], rank=lambda p: 0)


def test_a_plan_before_execution_is_unscored_and_counts_as_safe_not_off():
    plan = dataclasses.replace(_plan(), scores=None, safety=None, checks=None)
    assert plan.score == math.inf and plan.safe and not plan.off_body
    assert "inf" in candidate_table([plan])
