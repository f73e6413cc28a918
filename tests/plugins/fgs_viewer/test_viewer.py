"""The viewer's data (run directories, PLY layouts, forward kinematics), its server (localhost,
port in use) and the `fgs view` command. Browser tests are in test_browser.py."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys

import numpy as np
import pytest

from fgs_core.testing.scenes import apple_in_bowl_task, make_tabletop_scene
from fgs_core.types import Candidate, Forecast, JointTrajectory, Plan, PlanSegment, Score, make_transform
from fgs_viewer.data import ViewerError, from_live, from_run_dir, read_ply_or_viewer_error

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
JOINTS = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]
HOME = [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]


def make_forecast(n: int = 6, seed: int = 0) -> tuple:
    """The synthetic tabletop scene, its task and ``n`` scored candidates moving the apple."""
    rng = np.random.default_rng(seed)
    scene = make_tabletop_scene()
    task = apple_in_bowl_task(scene)
    apple = scene.object("apple_0").centroid
    cands, scores = [], []
    for i in range(n):
        goal = np.array([0.5, -0.12, 0.05]) + rng.uniform(-0.03, 0.03, 3) * [1, 1, 0]
        T = make_transform(translation=goal - apple)
        cands.append(Candidate("apple_0", T, {"sampler": "test", "i": i}))
        d = float(np.linalg.norm(goal[:2] - [0.5, -0.12]))
        scores.append(Score(total=d, terms={"E_inside": d, "Phi_workspace": 0.0}, feasible=i != 1, reason="" if i != 1 else "test: rejected"))
    return scene, task, Forecast.rank(cands, scores)


def _plan() -> Plan:
    t = np.linspace(0, 1.0, 11)
    q0 = np.asarray(HOME)
    q = q0 + np.outer(t, [0.3, 0.2, -0.2, 0.0, 0.0, 0.1])
    seg = PlanSegment("approach", JointTrajectory(tuple(JOINTS), t, q), "open")
    return Plan(status="ok", segments=(seg,), grasp_pose=np.eye(4), place_pose=make_transform(translation=[0.5, -0.12, 0.1]))


def write_run_dir(path, n: int = 6) -> dict:
    """A run directory as `fgs run` writes it: episode.json and a point-cloud scene.ply."""
    from fgs_core.types import EpisodeResult

    scene, task, fc = make_forecast(n)
    fc = fc.with_selection(fc.feasible_ranking[0], "auto")
    res = EpisodeResult(task="synthetic", seed=0, instruction="put the apple in the bowl", task_spec=task, forecast=fc, plan=_plan(), scene=scene.to_json())
    os.makedirs(path, exist_ok=True)
    with open(os.path.join(path, "episode.json"), "w") as fh:
        json.dump(res.to_json(), fh)
    pts = np.vstack([o.points for o in scene.objects] + [np.c_[np.random.default_rng(1).uniform([0.2, -0.4], [0.8, 0.4], (500, 2)), np.zeros(500)]])
    inst = np.concatenate([np.full(len(o.points), k) for k, o in enumerate(scene.objects)] + [np.full(500, -1)])
    col = np.vstack([o.colors for o in scene.objects] + [np.full((500, 3), 0.5)])
    dt = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("red", "u1"), ("green", "u1"), ("blue", "u1"), ("instance", "<i4")])
    data = np.empty(len(pts), dtype=dt)
    data["x"], data["y"], data["z"] = pts.T
    c = np.rint(col * 255).astype(np.uint8)
    data["red"], data["green"], data["blue"] = c.T
    data["instance"] = inst
    header = f"ply\nformat binary_little_endian 1.0\nelement vertex {len(pts)}\n" + "".join(
        f"property {t} {n}\n" for n, t in (("x", "float"), ("y", "float"), ("z", "float"), ("red", "uchar"), ("green", "uchar"), ("blue", "uchar"), ("instance", "int"))
    ) + "end_header\n"
    with open(os.path.join(path, "scene.ply"), "wb") as fh:
        fh.write(header.encode())
        fh.write(data.tobytes())
    return {"scene": scene, "forecast": fc, "task": task}


def test_run_dir_view(tmp_path):
    made = write_run_dir(str(tmp_path / "run"))
    view = from_run_dir(str(tmp_path / "run"))
    assert len(view.candidates) == 6 and view.moved == "apple_0"
    assert view.selected == made["forecast"].selected and view.selector == "auto"
    for o in made["scene"].objects:
        assert len(view.objects[o.id]) == len(o.points)
        assert np.allclose(view.objects[o.id].points, o.points, atol=1e-6)
    assert len(view.background) == 500
    c = view.candidates[3]
    moved = view.objects["apple_0"].moved(c["T"]).points.mean(axis=0)
    assert np.allclose(moved, made["scene"].object("apple_0").centroid + c["T"][:3, 3], atol=1e-6)
    assert view.ranked()[0]["rank"] == 0 and not view.candidates[1]["feasible"]
    assert view.plan_status == "ok" and view.grasp_pose is not None


def test_run_dir_without_instances_cuts_objects_by_their_bounds(tmp_path):
    write_run_dir(str(tmp_path / "run"))
    props, _ = read_ply_or_viewer_error(str(tmp_path / "run" / "scene.ply"))
    # rewrite the PLY without the instance property
    n = len(props["x"])
    dt = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("red", "u1"), ("green", "u1"), ("blue", "u1")])
    data = np.empty(n, dtype=dt)
    for k in dt.names:
        data[k] = props[k]
    header = f"ply\nformat binary_little_endian 1.0\nelement vertex {n}\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n"
    (tmp_path / "run" / "scene.ply").write_bytes(header.encode() + data.tobytes())
    view = from_run_dir(str(tmp_path / "run"))
    apple = make_tabletop_scene().object("apple_0")
    got = view.objects["apple_0"].points
    assert len(got) >= 0.95 * len(apple.points) and len(got) <= len(apple.points)
    assert got[:, 2].min() >= 0.003 and len(view.background) >= 500


def test_gaussian_ply_layout(tmp_path):
    n = 5
    props = {
        "x": np.arange(n, dtype="<f4"), "y": np.zeros(n, "<f4"), "z": np.zeros(n, "<f4"),
        "f_dc_0": np.full(n, 1.0, "<f4"), "f_dc_1": np.zeros(n, "<f4"), "f_dc_2": np.full(n, -1.0, "<f4"),
        "opacity": np.zeros(n, "<f4"),
        "scale_0": np.log(np.full(n, 0.01, "<f4")), "scale_1": np.log(np.full(n, 0.02, "<f4")), "scale_2": np.log(np.full(n, 0.03, "<f4")),
        "rot_0": np.ones(n, "<f4"), "rot_1": np.zeros(n, "<f4"), "rot_2": np.zeros(n, "<f4"), "rot_3": np.zeros(n, "<f4"),
    }
    dt = np.dtype([(k, "<f4") for k in props])
    data = np.empty(n, dt)
    for k in props:
        data[k] = props[k]
    header = f"ply\nformat binary_little_endian 1.0\nelement vertex {n}\n" + "".join(f"property float {k}\n" for k in props) + "end_header\n"
    path = tmp_path / "g.ply"
    path.write_bytes(header.encode() + data.tobytes())
    from fgs_viewer.data import _primitives_from_ply

    p = _primitives_from_ply(read_ply_or_viewer_error(str(path))[0])
    assert np.allclose(p.colors[0], [0.5 + 0.2820948, 0.5, 0.5 - 0.2820948], atol=1e-5)
    assert np.allclose(p.covariances[0], np.diag([1e-4, 4e-4, 9e-4]), atol=1e-9)
    assert np.allclose(p.opacities, 0.5)
    R = make_transform(rotation=[[0, -1, 0], [1, 0, 0], [0, 0, 1]])
    q = p.moved(R)
    assert np.allclose(q.covariances[0], np.diag([4e-4, 1e-4, 9e-4]), atol=1e-9)  # R S R^T


def test_not_a_run_dir(tmp_path):
    with pytest.raises(ViewerError, match="no episode.json"):
        from_run_dir(str(tmp_path))


def test_forward_kinematics_matches_pinocchio():
    pin = pytest.importorskip("pinocchio")
    from fgs_core.config import resolve_urdf
    from fgs_viewer.kinematics import load_chain

    urdf = resolve_urdf("airo:ur5e")
    chain = load_chain(urdf, "tool0", tcp_offset=[0, 0, 0.1])
    model = pin.buildModelFromUrdf(urdf)
    data = model.createData()
    fid = model.getFrameId("tool0")
    for q in (HOME, [0.3, -1.2, 1.4, -1.9, -1.5, 0.7]):
        qq = pin.neutral(model)
        for name, v in zip(JOINTS, q):
            qq[model.joints[model.getJointId(name)].idx_q] = v
        pin.framesForwardKinematics(model, data, qq)
        M = data.oMf[fid]
        tcp = M.rotation @ [0, 0, 0.1] + M.translation
        assert np.allclose(chain.tcp(dict(zip(JOINTS, q))), tcp, atol=1e-6)


def test_live_view_from_the_pipeline_objects():
    scene, task, fc = make_forecast(4)
    view = from_live(scene, fc, task, plan=_plan())
    assert view.moved == "apple_0" and len(view.candidates) == 4 and view.instruction == task.instruction
    assert view.arm_path is not None and view.arm_path.shape[0] == 11 and view.arm_times[-1] == pytest.approx(1.0)


# ------------------------------------------------------------------ server

viser = pytest.importorskip("viser")


def test_listens_on_localhost_and_refuses_a_busy_port():
    from fgs_viewer.app import ForecastViewer

    v = ForecastViewer(port=0)
    try:
        assert v.host == "127.0.0.1" and v.url.startswith("http://127.0.0.1:")
        with socket.create_connection(("127.0.0.1", v.port), timeout=5):
            pass
        with pytest.raises(ViewerError, match=rf"viewer port {v.port} on 127.0.0.1 is already in use.*--port"):
            ForecastViewer(port=v.port)
    finally:
        v.close()


def test_selector_times_out_to_the_default():
    from fgs_viewer.select import ViewerSelector, close_live_viewers

    scene, task, fc = make_forecast(5)
    try:
        sel = ViewerSelector(port=0, timeout_s=0.5, default="best")
        assert sel.select(fc, {"scene": scene, "task": task}) == fc.feasible_ranking[0] and sel.timed_out
        sel = ViewerSelector(port=0, timeout_s=0.3, default="none")
        assert sel.select(fc, {"scene": scene, "task": task}) is None
    finally:
        close_live_viewers()


def _fgs(*args, cwd):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([os.path.join(REPO, "plugins"), REPO, os.environ.get("PYTHONPATH", "")]))
    return subprocess.run([sys.executable, "-c", "from fgs_core.app.cli import main; main()", *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=120)


def test_fgs_view_command(tmp_path):
    write_run_dir(str(tmp_path / "run"))
    p = _fgs("view", str(tmp_path / "run"), "--once", cwd=str(tmp_path))
    assert p.returncode == 0, p.stderr
    assert "6 candidates" in p.stdout and "plan ok" in p.stdout
    p = _fgs("view", str(tmp_path / "nothing"), cwd=str(tmp_path))
    assert p.returncode == 2 and "does not exist; fgs view shows a run directory" in p.stderr and "Traceback" not in p.stderr
    busy = socket.socket()
    busy.bind(("127.0.0.1", 0))
    busy.listen(1)
    try:
        p = _fgs("view", str(tmp_path / "run"), "--port", str(busy.getsockname()[1]), cwd=str(tmp_path))
        assert p.returncode == 2 and "already in use" in p.stderr and "Traceback" not in p.stderr
    finally:
        busy.close()


def test_fgs_view_name_checks_its_switches_and_names_nothing_when_all_have_names(tmp_path):
    write_run_dir(str(tmp_path / "run"))  # objects named apple and bowl
    p = _fgs("view", str(tmp_path / "run"), "--all", cwd=str(tmp_path))
    assert p.returncode == 2 and "--all and --timeout go with --name" in p.stderr
    p = _fgs("view", str(tmp_path / "run"), "--name", "--timeout", "-1", cwd=str(tmp_path))
    assert p.returncode == 2 and "--timeout must be >= 0" in p.stderr
    p = _fgs("view", str(tmp_path / "run"), "--name", "--port", "0", cwd=str(tmp_path))
    assert p.returncode == 0 and "every object already has a name" in p.stdout and "--all" in p.stdout
    assert not (tmp_path / "run" / "names.json").exists()


def test_the_rerun_command_keeps_the_runs_overrides_but_its_directory_and_old_names(tmp_path):
    from fgs_viewer.app import rerun_command

    (tmp_path / "run" / ".hydra").mkdir(parents=True)
    (tmp_path / "run" / ".hydra" / "overrides.yaml").write_text(
        "- env=sim_nomask\n- ~labeller\n- instruction=put the apple in the bowl\n- detection.names=/old/names.json\n")
    cmd = rerun_command(str(tmp_path / "run"), str(tmp_path / "run" / "names.json"))
    import shlex

    assert shlex.split(cmd) == ["fgs", "run", "env=sim_nomask", "~labeller", "instruction=put the apple in the bowl",
                                f"detection.names={tmp_path / 'run' / 'names.json'}", f"hydra.run.dir={tmp_path / 'run'}-named"]


def test_live_viewer_follows_the_stages():
    from omegaconf import OmegaConf

    from fgs_viewer import plugin
    from fgs_viewer.select import _viewers, close_live_viewers

    scene, task, fc = make_forecast(5)
    cfg = OmegaConf.create({"viewer": {"live": True, "port": 0}, "robot": {"urdf": "airo:ur5e", "tool_frame": "tool0"}})
    ctx = {"config": cfg, "task": task}
    try:
        plugin.fgs_after_stage(stage="representation", result=scene, context=ctx, elapsed_s=0.0)
        viewer = next(iter(_viewers.values()))
        assert viewer._view.candidates == [] and set(viewer._view.objects) == {o.id for o in scene.objects}
        ctx["scene"] = scene
        plugin.fgs_after_stage(stage="selection", result=fc, context=ctx, elapsed_s=0.0)
        assert len(viewer._view.candidates) == 5 and len(viewer._cand_nodes) == 5
        ctx["forecast"] = fc
        plugin.fgs_after_stage(stage="planning", result=_plan(), context=ctx, elapsed_s=0.0)
        assert viewer._view.arm_path is not None and viewer._view.plan_status == "ok"
        # off unless asked
        before = len(_viewers)
        plugin.fgs_after_stage(stage="representation", result=scene, context={"config": OmegaConf.create({})}, elapsed_s=0.0)
        assert len(_viewers) == before
    finally:
        close_live_viewers()


def _with_sequence(run_dir: str, scene) -> list[np.ndarray]:
    """Adds a two-goal sequence to a run's episode.json: the bowl moves, a correction of 1 cm
    is measured, then the apple moves (the episode's candidates are the apple's step's)."""
    path = os.path.join(run_dir, "episode.json")
    ep = json.loads(open(path).read())
    T_bowl = make_transform(translation=[0.1, 0.0, 0.0])
    T_apple = np.asarray(next(c["transform"] for c in ep["candidates"] if c["index"] == ep["selected"]))
    steps = [{"step": 0, "goal": 1, "why": "the bowl moves first", "task_spec": {"object": "bowl_0"},
              "forecast": {"selected_candidate": {"index": 0, "transform": T_bowl.tolist()}}, "plan": {"status": "ok"},
              "update": {"objects": [{"object": "bowl_0", "residual_m": [0.0, 0.01, 0.0], "applied": True},
                                     {"object": "apple_0", "residual_m": [0.0, 0.0, 0.0]}]}},
             {"step": 1, "goal": 0, "why": "", "task_spec": {"object": "apple_0"},
              "forecast": {"selected_candidate": {"index": ep["selected"], "transform": T_apple.tolist()}}, "plan": {"status": "ok"}}]
    ep["sequence"] = {"steps": steps}
    ep["task_spec"]["object"] = "bowl_0"  # a plan's first goal, not the candidates' object
    open(path, "w").write(json.dumps(ep))
    return [T_bowl, T_apple]


def test_a_plan_of_several_goals_is_shown_on_a_step_timeline(tmp_path):
    from fgs_viewer.app import ForecastViewer

    made = write_run_dir(str(tmp_path / "run"))
    T_bowl, T_apple = _with_sequence(str(tmp_path / "run"), made["scene"])
    view = from_run_dir(str(tmp_path / "run"))
    assert [s["object"] for s in view.steps] == ["bowl_0", "apple_0"] and view.steps[0]["goal"] == 1
    assert view.candidate_step == 1 and view.moved == "apple_0"
    assert view.poses_after(0) == {}
    after1 = view.poses_after(1)
    assert set(after1) == {"bowl_0"} and np.allclose(after1["bowl_0"][:3, 3], [0.1, 0.01, 0.0])
    after2 = view.poses_after(2)
    assert np.allclose(after2["apple_0"], T_apple) and np.allclose(after2["bowl_0"], after1["bowl_0"])
    viewer = ForecastViewer(port=0)
    try:
        viewer.show(view)
        slider = next(h for h in viewer._gui if getattr(h, "label", "") == "step")
        assert slider.value == 2
        nodes = {n.name.rsplit("/", 1)[-1]: n for n in viewer._nodes if n.name.startswith("/scene/objects/")}
        assert np.allclose(nodes["apple_0"].position, T_apple[:3, 3], atol=1e-6)
        slider.value = 1
        assert np.allclose(nodes["apple_0"].position, 0.0) and np.allclose(nodes["bowl_0"].position, [0.1, 0.01, 0.0], atol=1e-6)
        assert "/selected/object" not in {n.name for n in viewer._nodes}  # the step slider shows a plan's choice
        assert not any(n.visible for n in viewer._cand_nodes.values())  # the candidates are the second step's
        slider.value = 2
        assert sum(n.visible for n in viewer._cand_nodes.values()) == 1
    finally:
        viewer.close()
