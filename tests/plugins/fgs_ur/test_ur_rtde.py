"""``env=ur_rtde``: the dry run, the joint-limit checks and the code path up to the connection.

No arm is reachable here: connecting goes to 127.0.0.1, where no UR controller listens.
"""

from __future__ import annotations

import dataclasses
import io
import os
import sys

import numpy as np
import pytest

from fgs_core.config import RobotConfig
from fgs_core.errors import ConfigError
from fgs_core.testing import EnvSuite
from fgs_core.types import JointTrajectory, Plan, PlanSegment
from fgs_ur.env import ConnectionFailed, MotionDeclined, TrajectoryRejected, URRTDEEnv, import_rtde
from fgs_ur.limits import JointLimits, check_plan, resample

pytest.importorskip("airo_models")

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
SAMPLE = os.path.join(REPO, "docs", "examples", "sample_capture")
ROBOT = dataclasses.asdict(RobotConfig())
JOINTS = tuple(ROBOT["arm_joints"])
HOME = np.asarray(ROBOT["home"], dtype=float)


def _segment(name, q0, dq, duration, n=51, gripper="open"):
    t = np.linspace(0.0, duration, n)
    s = 0.5 - 0.5 * np.cos(np.pi * t / duration)  # smooth start and stop; peak speed pi/2 |dq| / T
    q = np.asarray(q0)[None, :] + s[:, None] * np.asarray(dq)[None, :]
    return PlanSegment(name, JointTrajectory(JOINTS, t, q), gripper)


def _plan(dq0=0.5, duration=2.0, start=HOME):
    dq = np.zeros(6)
    dq[0] = dq0
    a = _segment("approach", start, dq, duration)
    b = _segment("lift", a.trajectory.positions[-1], -dq, duration, gripper="closed")
    return Plan(status="ok", segments=(a, b))


@pytest.fixture(scope="module")
def limits():
    from fgs_core.config import resolve_urdf

    return JointLimits.from_urdf(resolve_urdf("airo:ur5e"), JOINTS)


def _env(**kw):
    kw.setdefault("observation", SAMPLE)
    kw.setdefault("robot", ROBOT)
    kw.setdefault("out", io.StringIO())
    return URRTDEEnv(**kw)


class TestURRTDEDryRun(EnvSuite):
    @pytest.fixture
    def component(self):
        return _env()


def test_urdf_limits_of_the_ur5e(limits):
    assert limits.names == JOINTS
    assert np.allclose(limits.velocity, np.pi)
    assert limits.lower[2] == pytest.approx(-np.pi) and limits.upper[2] == pytest.approx(np.pi)  # the elbow
    assert limits.upper[0] == pytest.approx(2 * np.pi)


def test_a_slow_plan_passes(limits):
    rep = check_plan(_plan(), limits, speed_scale=1.0, start=HOME)
    assert rep.ok, rep.violations
    peak = np.pi / 2 * 0.5 / 2.0  # rad/s of joint 0
    assert rep.peak_velocity_ratio["shoulder_pan_joint"] == pytest.approx(peak / np.pi, rel=0.02)
    assert rep.duration_s == pytest.approx(4.0)


def test_dry_run_rejects_a_joint_speed_over_the_limit(limits):
    fast = _plan(dq0=3.0, duration=1.0)  # peak about 4.7 rad/s, limit pi
    rep = check_plan(fast, limits, speed_scale=1.0, start=HOME)
    assert [v.kind for v in rep.violations] == ["velocity", "velocity"]
    assert rep.violations[0].joint == "shoulder_pan_joint" and rep.violations[0].value > np.pi
    out = io.StringIO()
    env = _env(speed_scale=1.0, out=out)
    env.reset(0)
    with pytest.raises(TrajectoryRejected, match=r"shoulder_pan_joint moves at 4\.\d+ rad/s .* over its limit 2\.827 rad/s"):
        env.execute(fast)
    assert "VIOLATION (velocity)" in out.getvalue() and "dry run" in out.getvalue()
    # the speed scale slows it below the limit: the same plan passes at 0.25
    assert check_plan(fast, limits, speed_scale=0.25, start=HOME).ok


def test_position_limit_start_gap_and_time(limits):
    start = HOME.copy()
    start[2] = 3.0
    dq = np.zeros(6)
    dq[2] = 0.5  # the elbow goes to 3.5 rad > pi
    seg = _segment("reach", start, dq, 2.0)
    rep = check_plan(Plan(status="ok", segments=(seg,)), limits, start=HOME, position_margin=0.02)
    kinds = {v.kind for v in rep.violations}
    assert kinds == {"position", "start"}
    msg = [v.message for v in rep.violations if v.kind == "position"][0]
    assert "elbow_joint at 3.1" in msg and "outside [-3.122, 3.122]" in msg
    # a segment that does not start where the previous one ended
    a = _segment("a", HOME, np.zeros(6), 1.0)
    b = _segment("b", HOME + 0.2, np.zeros(6), 1.0)
    rep = check_plan(Plan(status="ok", segments=(a, b)), limits, start=HOME)
    assert [v.kind for v in rep.violations] == ["gap"] and "the end of segment 'a'" in rep.violations[0].message
    # times that do not increase
    t = a.trajectory.times.copy()
    t[5] = t[4]
    bad = PlanSegment("a", JointTrajectory(JOINTS, t, a.trajectory.positions), "open")
    assert [v.kind for v in check_plan(Plan(status="ok", segments=(bad,)), limits).violations] == ["time"]
    # the wrong joints
    other = PlanSegment("x", JointTrajectory(tuple(reversed(JOINTS)), a.trajectory.times, a.trajectory.positions), "open")
    assert [v.kind for v in check_plan(Plan(status="ok", segments=(other,)), limits).violations] == ["joints"]


def test_dry_run_prints_and_moves_nothing():
    out = io.StringIO()
    env = _env(out=out)
    obs = env.reset(0)
    after = env.execute(_plan(start=np.asarray(obs.robot.positions)))
    text = out.getvalue()
    assert "dry run, nothing moves" in text and "limits: OK" in text and "approach" in text and "lift" in text
    assert env._rtde is None  # never connected
    assert np.allclose(after.robot.positions, obs.robot.positions)
    outcome = env.evaluate(None)
    assert outcome.success is False and outcome.failure_reason is None
    assert outcome.details["executed"] is False and outcome.details["limits_ok"] is True


def test_options_are_checked():
    with pytest.raises(ConfigError, match=r"speed_scale=1.5: must be in \(0, 1\]"):
        _env(speed_scale=1.5)
    with pytest.raises(ConfigError, match="needs the controller's address"):
        _env(dry_run=False, host=None)
    with pytest.raises(ConfigError, match="max_joint_velocity must be 6 positive values"):
        _ = _env(max_joint_velocity=[1.0, 1.0]).limits
    with pytest.raises(ConfigError, match="observation=PATH"):
        _env(observation=None).reset(0)


def test_a_lower_velocity_override_rejects_more():
    env = _env(max_joint_velocity=[0.3] * 6, speed_scale=1.0)
    obs = env.reset(0)
    with pytest.raises(TrajectoryRejected, match="over its limit 0.270 rad/s"):
        env.execute(_plan(start=np.asarray(obs.robot.positions)))


def test_motion_needs_confirmation():
    env = _env(dry_run=False, host="127.0.0.1")
    from fgs_recorded.loaders import load_observation

    obs = load_observation(SAMPLE)
    env._obs = env._current = obs  # the live joint state would be read on connect
    asked = []
    env._input = lambda prompt: asked.append(prompt) or "no"
    with pytest.raises(MotionDeclined, match="nothing moved"):
        env.execute(_plan(start=np.asarray(obs.robot.positions)))
    assert "Type 'yes'" in asked[0] and "emergency stop" in asked[0]

    def eof(prompt):
        raise EOFError

    env._input = eof  # no terminal: no motion
    with pytest.raises(MotionDeclined):
        env.execute(_plan(start=np.asarray(obs.robot.positions)))


def test_confirmed_motion_goes_as_far_as_the_connection():
    pytest.importorskip("rtde_control")
    env = _env(dry_run=False, host="127.0.0.1", input_fn=lambda prompt: "yes")
    from fgs_recorded.loaders import load_observation

    obs = load_observation(SAMPLE)
    env._obs = env._current = obs
    with pytest.raises(ConnectionFailed, match=r"could not connect to the UR controller at 127\.0\.0\.1 .*30004"):
        env.execute(_plan(start=np.asarray(obs.robot.positions)))
    with pytest.raises(ConnectionFailed):
        env.reset(0)  # a live reset reads the joints from the controller


def test_missing_ur_rtde_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "rtde_control", None)  # as if ur-rtde were not installed
    with pytest.raises(ImportError, match=r"pip install forecast-gs\[ur\]"):
        import_rtde()


def test_resample_keeps_the_ends():
    t = np.array([0.0, 1.0, 2.0])
    q = np.array([[0.0], [1.0], [0.0]])
    ts, qs = resample(t, q, 0.3)
    assert ts[0] == 0.0 and ts[-1] == 2.0 and np.all(np.diff(ts) > 0) and np.all(np.diff(ts) <= 0.3 + 1e-12)
    assert qs[0, 0] == 0.0 and qs[-1, 0] == 0.0 and qs.max() <= 1.0


def test_hydra_composes_env_ur_rtde():
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from fgs_core.app.pipeline import instantiate_component
    from fgs_core.registry import build_plugin_system, register_configs

    register_configs(build_plugin_system(extra_modules=["fgs_ur.plugin", "fgs_recorded.plugin"]))
    GlobalHydra.instance().clear()
    with initialize_config_module(config_module="fgs_conf", version_base="1.3"):
        cfg = compose("config", overrides=["env=ur_rtde", f"+observation={SAMPLE}", "env.speed_scale=0.1"])
        env = instantiate_component(cfg, "env", task={}, robot=ROBOT)
    GlobalHydra.instance().clear()
    assert isinstance(env, URRTDEEnv) and env.options.dry_run and env.options.speed_scale == 0.1 and env.options.observation == SAMPLE


class _RecordingController:
    """Stands in for the arm past the connection (no UR controller here): records what the
    env streams, so the timing, the speed scale and the suction switching can be checked."""

    def __init__(self):
        self.calls = []

    def initPeriod(self):
        return 0

    def waitPeriod(self, t0):
        pass

    def servoJ(self, q, speed, acc, dt, lookahead, gain):
        self.calls.append(("servoJ", list(q), dt, lookahead, gain))

    def servoStop(self):
        self.calls.append(("servoStop",))

    def moveJ(self, q, speed, acc):
        self.calls.append(("moveJ", list(q), speed, acc))

    def setStandardDigitalOut(self, pin, level):
        self.calls.append(("io", pin, level))


def test_streaming_follows_the_timing_at_the_speed_scale():
    env = _env(dry_run=False, host="127.0.0.1", speed_scale=0.5, control_hz=100.0, gripper_settle_s=0.0, suction_output=2)
    ctrl = _RecordingController()
    env._rtde = (ctrl, None, ctrl)
    plan = _plan(dq0=0.5, duration=2.0)
    env._run(plan, HOME + 0.01)  # 0.01 rad off the start: a slow moveJ first
    kinds = [c[0] for c in ctrl.calls]
    assert kinds[0] == "moveJ" and np.allclose(ctrl.calls[0][1], HOME)
    servo = [c for c in ctrl.calls if c[0] == "servoJ"]
    # each 2 s segment runs 4 s at half speed: 400 periods of 10 ms plus the last sample
    assert len(servo) == 2 * 401
    assert all(c[2] == pytest.approx(0.01) for c in servo)
    q = np.array([c[1] for c in servo])
    assert np.abs(np.diff(q, axis=0)).max() <= 0.5 * np.pi / 2 / 2.0 * 0.5 * 0.01 * 1.01 + 1e-9  # peak speed x scale x dt
    assert np.allclose(q[400], HOME + [0.5, 0, 0, 0, 0, 0]) and np.allclose(q[-1], HOME)
    io = [c for c in ctrl.calls if c[0] == "io"]
    assert io == [("io", 2, False), ("io", 2, True)]  # open for the approach, closed for the lift
    assert kinds.index("io") < kinds.index("servoJ") and kinds[-1] == "servoStop"


class _VacuumSwitch:
    """The receive interface's digital input of a vacuum switch that reads sealed from the
    ``seal_after``-th poll on (None: never)."""

    def __init__(self, pin, seal_after=None):
        self.pin, self.seal_after, self.polls = pin, seal_after, 0

    def getDigitalInState(self, pin):
        assert pin == self.pin
        self.polls += 1
        return self.seal_after is not None and self.polls > self.seal_after


def _probe_plan(depth=0.2, duration=1.0):
    down = np.zeros(6)
    down[1] = depth
    a = _segment("approach", HOME, down * 0.5, duration)
    q0 = a.trajectory.positions[-1]
    out = _segment("probe", q0, down, duration, gripper="closed").trajectory
    t, q = np.asarray(out.times), np.asarray(out.positions)
    probe = PlanSegment("probe", JointTrajectory(JOINTS, np.concatenate([t, t[-1] + (t[-1] - t[::-1])[1:]]), np.concatenate([q, q[::-1][1:]])),
                        "closed", until_contact=True)
    lift = _segment("lift", q0, -down * 0.5, duration, gripper="closed")
    return Plan(status="ok", segments=(a, probe, lift)), q0


def test_a_guarded_probe_without_a_vacuum_switch_is_skipped():
    out = io.StringIO()
    env = _env(dry_run=False, host="127.0.0.1", control_hz=100.0, speed_scale=1.0, gripper_settle_s=0.0, out=out)
    ctrl = _RecordingController()
    env._rtde = (ctrl, None, ctrl)
    plan, q0 = _probe_plan()
    env._run(plan, HOME)
    servo = np.array([c[1] for c in ctrl.calls if c[0] == "servoJ"])
    assert len(servo) == 2 * 101  # approach and lift only
    assert servo[:, 1].max() <= q0[1] + 1e-9  # never beyond the probe's start
    assert "skipping the guarded segment 'probe'" in out.getvalue()


@pytest.mark.parametrize("seal_after", [30, None])
def test_a_guarded_probe_turns_back_where_the_cup_seals(seal_after):
    env = _env(dry_run=False, host="127.0.0.1", control_hz=100.0, speed_scale=1.0, gripper_settle_s=0.0, seal_input=3)
    ctrl = _RecordingController()
    switch = _VacuumSwitch(3, seal_after)
    env._rtde = (ctrl, switch, ctrl)
    plan, q0 = _probe_plan()
    env._run(plan, HOME)
    servo = np.array([c[1] for c in ctrl.calls if c[0] == "servoJ"])
    probe = servo[101:-101]
    deepest = probe[:, 1].max()
    if seal_after is None:  # never sealed: the whole probe, out and back
        assert len(probe) == 201 and deepest == pytest.approx(q0[1] + 0.2)
    else:  # sealed on the 30th sample (one poll before the probe): it turns back there, retracing the path
        assert q0[1] < deepest < q0[1] + 0.2 and len(probe) < 201
        k = int(np.argmax(probe[:, 1]))
        assert k == seal_after - 1
        assert np.all(np.diff(probe[k:, 1]) <= 1e-9)  # only back up from there
    assert np.allclose(probe[-1], q0, atol=1e-3) and np.allclose(servo[-101], q0, atol=1e-9)  # the lift starts at the probe's start
