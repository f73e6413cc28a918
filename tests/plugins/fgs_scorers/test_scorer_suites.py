"""Every scorer of fgs_scorers passes the scorer conformance suite, and the filters work."""

import numpy as np
import pytest
from scorer_helpers import place

from fgs_core.errors import ConfigError
from fgs_core.testing import scenes
from fgs_core.testing.suites import ScorerSuite
from fgs_scorers.collision import FclScorer
from fgs_scorers.composite import CompositeScorer
from fgs_scorers.constraints import ConstraintsScorer
from fgs_scorers.support import SupportScorer
from fgs_scorers.workspace import WorkspaceScorer


class TestScorerSuite(ScorerSuite):
    @pytest.fixture(params=[ConstraintsScorer, WorkspaceScorer, SupportScorer, FclScorer, CompositeScorer], ids=lambda c: c.__name__)
    def component(self, request):
        return request.param()


@pytest.fixture
def scene():
    return scenes.make_tabletop_scene()


@pytest.fixture
def task(scene):
    return scenes.apple_in_bowl_task(scene)


def test_fcl_detects_an_overlap_and_not_a_clear_placement(scene, task):
    fclsc = FclScorer()
    in_bowl = place(scene, "apple_0", [0.5, -0.12], z_bottom=0.008 + 0.005)
    through_cube = place(scene, "apple_0", [0.38, 0.0])  # the cube stands there
    through_wall = place(scene, "apple_0", [0.5, -0.12 + 0.08])  # straddling the bowl's wall
    in_table = place(scene, "apple_0", [0.6, 0.2], z_bottom=-0.03)
    free = place(scene, "apple_0", [0.7, 0.3], z_bottom=0.003)
    s = fclsc.score(scene, task, [in_bowl, through_cube, through_wall, in_table, free])
    assert s[0].feasible and s[0].terms["Phi_collision"] == 0.0
    assert not s[1].feasible and "cube_0" in s[1].reason and s[1].terms["Phi_collision"] > 0.01
    assert not s[2].feasible and "bowl_0" in s[2].reason
    assert not s[3].feasible and "table" in s[3].reason
    assert s[4].feasible and s[4].terms["Phi_collision"] == 0.0 and s[4].terms["Phi_clearance"] == 0.0


def test_fcl_penetration_grows_with_overlap(scene, task):
    fclsc = FclScorer()
    cube = scene.object("cube_0").centroid
    grazing = place(scene, "apple_0", [cube[0], cube[1] + 0.025 + 0.04 - 0.008])
    deep = place(scene, "apple_0", [cube[0], cube[1] + 0.01])
    s = fclsc.score(scene, task, [grazing, deep])
    assert 0 < s[0].terms["Phi_collision"] < s[1].terms["Phi_collision"]


def test_clearance_is_penalised_near_an_obstacle(scene, task):
    cube = scene.object("cube_0").centroid
    close = place(scene, "apple_0", [cube[0], cube[1] + 0.025 + 0.04 + 0.004], z_bottom=0.003)
    s = FclScorer(clearance=0.02).score(scene, task, [close])[0]
    assert s.feasible and 0 < s.terms["Phi_clearance"] <= 0.02


def test_composite_rejects_severe_violations_with_reasons_and_keeps_totals(scene, task):
    comp = CompositeScorer()
    good = place(scene, "apple_0", [0.5, -0.12], z_bottom=0.013)
    outside = place(scene, "apple_0", [0.95, 0.0], z_bottom=0.003)  # beyond the workspace
    in_cube = place(scene, "apple_0", [0.38, 0.0])
    s = comp.score(scene, task, [good, outside, in_cube])
    assert s[0].feasible and s[0].reason == ""
    assert not s[1].feasible and "workspace" in s[1].reason and "relation violated" in s[1].reason
    assert not s[2].feasible and "collision with cube_0" in s[2].reason
    assert all(np.isfinite(x.total) for x in s) and s[0].total < s[1].total and s[0].total < s[2].total
    assert s[1].total == pytest.approx(s[1].terms["E"] + s[1].terms["Phi"])


def test_composite_extra_reject_thresholds(scene, task):
    comp = CompositeScorer(scorers=["constraints", "support"], reject={"support_overhang": 0.1})
    over_edge = place(scene, "apple_0", [0.5, -0.12 + 0.065], z_bottom=0.013)
    s = comp.score(scene, task, [over_edge])[0]
    assert not s.feasible and "support_overhang" in s.reason


def test_composite_weights_scale_phi(scene, task):
    c = place(scene, "apple_0", [0.5, -0.12 + 0.05], z_bottom=0.013)
    a = CompositeScorer(scorers=["constraints", "support"]).score(scene, task, [c])[0]
    b = CompositeScorer(scorers=["constraints", "support"], lam=3.0).score(scene, task, [c])[0]
    assert a.terms["Phi"] > 0 and b.terms["Phi"] == pytest.approx(3 * a.terms["Phi"])
    assert b.terms["E"] == pytest.approx(a.terms["E"])


def test_composite_config_errors():
    with pytest.raises(ConfigError, match="name no scorer"):
        CompositeScorer(scorers=["constraints"], weights={"fcll": 2.0})
    CompositeScorer(scorers=["constraints"], weights={"fcl": 2.0})  # a known scorer left out: ignored
    with pytest.raises(ConfigError, match="no scorer named"):
        CompositeScorer(scorers=["constraints", "nonexistent"])


def test_constraints_unknown_kind_in_config_is_a_config_error():
    with pytest.raises(ConfigError, match="unknown relation kind"):
        ConstraintsScorer(weights={"insde": 2.0})
    with pytest.raises(ConfigError, match="unknown parameter"):
        ConstraintsScorer(params={"inside": {"marginn": 0.1}})


def test_workspace_penalises_leaving_the_reach(scene, task):
    ws = WorkspaceScorer(max_reach=0.6)
    near = place(scene, "apple_0", [0.5, 0.0], z_bottom=0.003)
    far = place(scene, "apple_0", [0.7, 0.3], z_bottom=0.003)
    s = ws.score(scene, task, [near, far])
    assert s[0].terms["Phi_workspace"] == 0 and s[0].feasible
    assert s[1].terms["workspace_reach_m"] == pytest.approx(np.hypot(0.7, 0.3) - 0.6, abs=1e-6) and not s[1].feasible


def test_support_penalises_overhang_and_floating(scene, task):
    sup = SupportScorer()
    centre = place(scene, "apple_0", [0.5, -0.12], z_bottom=0.013)
    edge = place(scene, "apple_0", [0.5, -0.12 + 0.075], z_bottom=0.013)
    floating = place(scene, "apple_0", [0.5, -0.12], z_bottom=0.10)
    s = sup.score(scene, task, [centre, edge, floating])
    assert all(s[0].terms[t] == 0 for t in ("support_com_m", "support_overhang", "support_tilt_rad", "support_gap_m"))
    assert s[1].terms["support_com_m"] > 0 and s[1].terms["support_overhang"] > 0.3
    assert s[2].terms["support_gap_m"] > 0.05
    # the room preference: smooth, smaller in the middle than near the edge, off with w_room=0
    off_centre = place(scene, "apple_0", [0.5, -0.12 + 0.02], z_bottom=0.013)
    r = sup.score(scene, task, [centre, off_centre])
    assert 0 <= r[0].terms["support_room_m"] < r[1].terms["support_room_m"]
    assert r[0].terms["Phi_support"] == pytest.approx(0.2 * r[0].terms["support_room_m"])
    assert SupportScorer(w_room=0.0).score(scene, task, [centre])[0].terms["Phi_support"] == 0
