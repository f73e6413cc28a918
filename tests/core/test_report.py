import csv
import json
import os

from fgs_core.app.report import write_report


def _summary(d, task, variant, succ, overrides=None):
    os.makedirs(d, exist_ok=True)
    if overrides is not None:  # as Hydra writes them beside a multirun job
        os.makedirs(os.path.join(d, ".hydra"), exist_ok=True)
        with open(os.path.join(d, ".hydra", "overrides.yaml"), "w") as f:
            f.write("".join(f"- {o}\n" for o in overrides))
    with open(os.path.join(d, "summary.json"), "w") as f:
        json.dump({"task": task, "variant": variant, "trials": 25, "successes": succ, "success_rate": succ / 25,
                   "max_consecutive": 5, "mean_consecutive": 2.5, "position_error_cm_mean": 0.8, "position_error_cm_std": 0.2}, f)


def test_report_writes_table_i_layout_and_plot(tmp_path):
    _summary(tmp_path / "0", "apple_to_bowl", "auto", 24)
    _summary(tmp_path / "1", "apple_to_bowl", "oracle", 25)
    _summary(tmp_path / "2", "cutter_to_box", "auto", 20)
    paths = write_report([str(tmp_path)], str(tmp_path / "report"))
    md = open(paths["markdown"]).read()
    assert "24/25" in md and "25/25" in md and "20/25" in md
    assert "paper (real UR5)" in md and "ours (sim)" in md
    header, *rows = list(csv.reader(open(paths["csv"])))
    assert [r[0] for r in rows] == ["Max Consecutive", "Mean Consecutive", "Successful Place Rate", "95 % interval (Wilson)", "Mean Position Error (cm)", "Std Position Error (cm)"]
    # Cutter to Box columns come before Apple to Bowl ones, as in the paper.
    assert header.index("Cutter to Box / ours (sim) / auto") < header.index("Apple to Bowl / ours (sim) / auto")
    assert os.path.getsize(paths["plot"]) > 1000


def test_report_without_summaries_is_a_clear_error(tmp_path):
    import pytest

    with pytest.raises(FileNotFoundError, match="no summary.json"):
        write_report([str(tmp_path)], str(tmp_path))


def test_summaries_of_one_variant_are_told_apart_by_their_overrides(tmp_path):
    # a sweep over env without an experiment: both jobs are variant "auto"; neither may vanish
    _summary(tmp_path / "0", "apple_to_bowl", "auto", 25, ["experiment=auto", "task=apple_to_bowl", "trials=25"])
    _summary(tmp_path / "1", "apple_to_bowl", "auto", 21, ["env=sim_miscalibrated", "experiment=auto", "task=apple_to_bowl", "trials=25"])
    _summary(tmp_path / "2", "apple_to_bowl", "rekep", 20)  # no overrides file: labelled by its variant
    _summary(tmp_path / "3", "apple_to_bowl", "rekep", 19)
    paths = write_report([str(tmp_path)], str(tmp_path / "report"), with_paper=False)
    header, *rows = list(csv.reader(open(paths["csv"])))
    assert header[1:] == ["Apple to Bowl / ours (sim) / auto", "Apple to Bowl / ours (sim) / auto [env=sim_miscalibrated]",
                          "Apple to Bowl / ours (sim) / rekep (2)", "Apple to Bowl / ours (sim) / rekep (3)"]
    rate = next(r for r in rows if r[0] == "Successful Place Rate")
    assert rate[1:] == ["25/25", "21/25", "20/25", "19/25"]


def test_report_compares_every_column_with_a_baseline(tmp_path):
    import pytest

    for k, (task, variant, succ) in enumerate([("cutter_to_box", "auto", 25), ("cutter_to_box", "rekep", 15),
                                               ("apple_to_bowl", "auto", 23), ("apple_to_bowl", "rekep", 23)]):
        _summary(tmp_path / str(k), task, variant, succ)
    paths = write_report([str(tmp_path)], str(tmp_path / "report"), with_paper=False, against="rekep")
    header, *rows = list(csv.reader(open(paths["comparison"])))
    assert header[:4] == ["column", "task", "successes", "rekep"]
    by_task = {r[1]: r for r in rows}
    assert by_task["Cutter to Box"][2:5] == ["25/25", "15/25", "+40.0 pp"]
    assert float(by_task["Cutter to Box"][5]) == pytest.approx(0.000636, abs=1e-6)  # Fisher, two-sided: 2 * C(40,25)/C(50,25)
    assert by_task["Apple to Bowl"][4:] == ["+0.0 pp", "1"]
    assert by_task["all tasks"][2:4] == ["48/50", "38/50"]
    assert "Against `rekep`" in open(paths["markdown"]).read()
    with pytest.raises(ValueError, match="no such column; the columns are auto, rekep"):
        write_report([str(tmp_path)], str(tmp_path / "report"), against="ReKep")


def test_the_papers_table_is_data_and_another_can_be_given(tmp_path):
    import pytest

    from fgs_core.app.report import load_paper_table

    shipped = load_paper_table()
    assert shipped.tasks == ("cutter_to_box", "apple_to_bowl", "sponge_to_tray") and shipped.trials == 25
    assert shipped.columns["apple_to_bowl"]["auto"]["successes"] == 23
    run = tmp_path / "run"
    run.mkdir()
    (run / "summary.json").write_text(json.dumps({"task": "stack_cups", "variant": "auto", "trials": 10, "successes": 7,
                                                  "success_rate": 0.7, "max_consecutive": 4, "mean_consecutive": 2.3}))
    other = tmp_path / "paper.yaml"
    other.write_text("source: their robot\ntrials: 20\ntasks: [{name: stack_cups, title: Stack Cups}]\n"
                     "rows: [{title: Rate, key: rate, decimals: null}]\ncolumns: {stack_cups: {theirs: {successes: 12}}}\n")
    paths = write_report([str(run)], str(tmp_path / "out"), paper_table=str(other))
    table = open(paths["markdown"]).read()
    assert "Stack Cups / ours (sim) / auto" in table and "Stack Cups / their robot / theirs" in table
    assert "| Rate | 7/10 | 12/20 |" in table
    (tmp_path / "bad.yaml").write_text("tasks: 3\n")
    with pytest.raises(ValueError, match="bad.yaml: not a paper table"):
        write_report([str(run)], str(tmp_path / "out2"), paper_table=str(tmp_path / "bad.yaml"))


def test_every_rate_has_its_95_percent_wilson_interval(tmp_path):
    import math

    import pytest

    from fgs_core.app.report import rate_interval

    def wilson(k, n, z=1.959963984540054):
        p = k / n
        centre, half = (p + z * z / (2 * n)) / (1 + z * z / n), z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
        return centre - half, centre + half

    for k, n in [(21, 25), (25, 25), (0, 25), (7, 10)]:
        assert rate_interval(k, n) == pytest.approx(wilson(k, n), abs=1e-9)
    run = tmp_path / "run"
    run.mkdir()
    (run / "summary.json").write_text(json.dumps({"task": "apple_to_bowl", "variant": "auto", "trials": 25, "successes": 21,
                                                  "success_rate": 0.84, "max_consecutive": 9, "mean_consecutive": 5.0}))
    table = open(write_report([str(run)], str(tmp_path / "out"))["markdown"]).read()
    row = next(line for line in table.splitlines() if line.startswith("| 95 % interval (Wilson)"))
    assert row.split(" | ")[1] == "65–94 %"  # ours, 21/25: 0.654-0.944
    assert "75–98 %" in row  # the paper's auto, 23/25


def test_an_override_read_from_a_file_labels_its_column_escaped(tmp_path):
    """overrides.yaml is file text: a terminal escape or a newline in it shows as an escape."""
    _summary(tmp_path / "0", "apple_to_bowl", "auto", 25, ["task=apple_to_bowl"])
    _summary(tmp_path / "1", "apple_to_bowl", "auto", 21, ['"env=x\\e[31m\\nfgs: forged"', "task=apple_to_bowl"])
    paths = write_report([str(tmp_path)], str(tmp_path / "report"), with_paper=False)
    md = open(paths["markdown"]).read()
    assert "\x1b" not in md and "\nfgs: forged" not in md and "\\x1b[31m\\nfgs: forged" in md
