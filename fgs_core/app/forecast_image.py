"""``forecast.png``: the ranked candidates rendered from the representation.

Each tile is the scene with the moved object at the candidate's pose, rendered by the scene
itself (``Scene.render``) from one camera, labelled with its rank, total score and largest
terms; the selected candidate has a green frame, rejected ones a red frame and their reason.
"""

from __future__ import annotations

import numpy as np

from fgs_core.types import CameraInfo, Forecast, Scene

GREEN, RED, GREY = (40, 200, 60), (220, 40, 40), (150, 150, 150)


def _label_lines(rank: int, index: int, score, selected: bool) -> list[str]:
    head = f"#{rank + 1} (cand {index}) E+lPhi={score.total:.3g}" + (" SELECTED" if selected else "")
    terms = sorted(((k, v) for k, v in score.terms.items() if v), key=lambda kv: -abs(kv[1]))[:3]
    lines = [head] + [f"{k}={v:.3g}" for k, v in terms]
    if not score.feasible:
        lines.append(f"rejected: {score.reason}"[:48])
    return lines


def render_forecast_grid(scene: Scene, forecast: Forecast, path: str, camera: CameraInfo, max_tiles: int = 8, columns: int = 4) -> None:
    """Write the grid image to ``path``. Shows the best ``max_tiles`` candidates in rank order
    (with the selected one always included); with no feasible candidate it shows the best
    rejected ones, so the image says why."""
    from PIL import Image, ImageDraw

    order = list(forecast.ranking[:max_tiles])
    if forecast.selected is not None and forecast.selected not in order:
        order = [forecast.selected] + order[: max_tiles - 1]
    base = scene.render(camera).rgb
    tiles = [(None, base)]
    for index in order:
        cand = forecast.candidates[index]
        tiles.append((index, scene.transform(cand.object_id, cand.T).render(camera).rgb))
    h, w = base.shape[:2]
    text_h = 72
    columns = max(1, min(columns, len(tiles)))
    rows = (len(tiles) + columns - 1) // columns
    canvas = Image.new("RGB", (columns * w, rows * (h + text_h)), (255, 255, 255))
    draw = ImageDraw.Draw(canvas)
    rank_of = {c: r for r, c in enumerate(forecast.ranking)}
    for k, (index, img) in enumerate(tiles):
        x, y = (k % columns) * w, (k // columns) * (h + text_h)
        canvas.paste(Image.fromarray(np.asarray(img, dtype=np.uint8)), (x, y))
        if index is None:
            lines, colour = ["current scene (observed)"], GREY
        else:
            score = forecast.scores[index]
            selected = index == forecast.selected
            lines = _label_lines(rank_of[index], index, score, selected)
            colour = GREEN if selected else (GREY if score.feasible else RED)
        draw.rectangle([x, y, x + w - 1, y + h - 1], outline=colour, width=4 if colour == GREEN else 2)
        for j, line in enumerate(lines):
            draw.text((x + 3, y + h + 2 + 13 * j), line, fill=(0, 0, 0))
    canvas.save(path)
