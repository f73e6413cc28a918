"""Configs of ``selector=human_viewer`` and ``labeller=human_viewer`` (dataclasses only; viser is imported when they run)."""

from __future__ import annotations

from dataclasses import dataclass

from fgs_core.options import in_range, non_negative, positive


@dataclass
class ViewerAddress:
    """Where the browser viewer listens, declared once for the selector, the labeller, the live
    viewer of ``fgs run`` and ``fgs view``: ``host`` 127.0.0.1 serves this machine only,
    0.0.0.0 the network; ``port`` 0 takes a free one."""

    host: str = "127.0.0.1"
    port: int = in_range(8080, 0, 65535)


@dataclass
class ViewerSelectorConfig(ViewerAddress):
    """``selector=human_viewer``: a person clicks one of the ``top`` best candidates in the
    browser viewer at ``host:port`` (``pip install forecast-gs[viewer]``). ``timeout_s``: 0
    waits forever; after it, ``default`` (``best`` or ``none``) is taken. ``host`` 127.0.0.1
    serves this machine only; 0.0.0.0 serves the network."""

    _target_: str = "fgs_viewer.select.ViewerSelector"
    top: int = positive(10)
    timeout_s: float = non_negative(0.0)
    default: str = "best"
    show_infeasible: bool = False


@dataclass
class ViewerLabellerConfig(ViewerAddress):
    """``labeller=human_viewer``: a person names the instances of a class-agnostic detector
    (``detector=geometric``) in the browser viewer at ``host:port``: a button per vocabulary
    word (the first ``max_words``, the instruction's nouns first), a text box for any other
    name, *Skip* and *Done naming*. ``timeout_s``: 0 waits forever; after it, the instances
    not named yet stay unnamed. ``show_scene`` draws the rest of the observation in grey;
    ``pick_distance`` (metres) is how near a click's ray must pass an instance's points to
    choose it. The same viewer serves a later ``selector=human_viewer`` on the same port."""

    _target_: str = "fgs_viewer.naming.ViewerLabeller"
    timeout_s: float = non_negative(0.0)
    max_words: int = positive(24)
    point_size: float = positive(0.004)
    show_scene: bool = True
    pick_distance: float = non_negative(0.02)


@dataclass
class ViewerSettings(ViewerAddress):
    """``viewer``: the browser viewer during ``fgs run``. ``live``: show the scene, the ranked
    candidates and the plan as the stages produce them, at ``host:port``; ``keep_open_s``: how
    long the viewer stays up after the episode (``fgs view RUN_DIR`` shows a finished run)."""

    live: bool = False
    keep_open_s: float = non_negative(0.0)


@dataclass
class RerunLogSettings:
    """``log=rerun``: write the episode as a rerun recording, ``RUN_DIR/<rrd>`` (``pip install
    forecast-gs[rerun]``; open it with ``rerun RUN_DIR/episode.rrd``): the cameras (pinhole,
    pose, RGB, depth, masks), the scene's points, every candidate with its score and terms, the
    chosen one, the grasp and place poses, the planned joint trajectory and the tool path.
    ``images``: log the camera images (false: poses and intrinsics only, a smaller file);
    ``max_scene_points``: the scene's points are thinned to about this many;
    ``candidate_points``: each candidate's moved object to about this many points (0: only its
    centre)."""

    rrd: str = "episode.rrd"
    images: bool = True
    max_scene_points: int = positive(200_000)
    candidate_points: int = non_negative(500)
