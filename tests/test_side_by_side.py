"""sim.research.side_by_side: several evaluation folders in one strip plot, each table printed."""

import json

import pytest

from sim.research.report import report, run_rows
from sim.research.side_by_side import main, read_reports


def _summary(band, collisions=0):
    return {"in_band_fraction_last_500s": band, "in_band_fraction_last_500s_all_round": band,
            "collisions": collisions, "regions": {},
            "limiter": {"vetoed_steps": 0, "vetoed_steps_last_500s": 0}}


def _folder(tmp_path, name, bands):
    folder = tmp_path / name
    folder.mkdir()
    rep = report(run_rows({seed: {"exp1": _summary(b)} for seed, b in enumerate(bands)}))
    (folder / "report.json").write_text(json.dumps({"title": name, **rep}))
    return folder


def test_two_folders_in_one_figure_with_their_tables(tmp_path, capsys):
    a = _folder(tmp_path, "oracle-l4_nolimiter", [0.80, 0.84, 0.82])
    b = _folder(tmp_path, "nolimiter", [0.96, 0.50, 0.90])
    reports = read_reports([a, b])
    assert list(reports) == ["oracle-l4_nolimiter", "nolimiter"]
    assert reports["nolimiter"]["experiments"]["exp1"]["all"]["worst_in_band"] == 0.50
    png = tmp_path / "plots" / "both.png"
    assert main([str(a), str(b), "--out", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    out = capsys.readouterr().out
    assert out.index("oracle-l4_nolimiter\n") < out.index("| exp1 | tuning (0-2) | 82.0% |")
    assert "| exp1 | tuning (0-2) | 90.0% | 50.0% (1) | 1 of 3 |" in out


def test_a_folder_without_a_report_is_named(tmp_path, capsys):
    a = _folder(tmp_path, "x", [0.9])
    with pytest.raises(ValueError, match="'.*empty' has no report.json"):
        read_reports([a, tmp_path / "empty"])
    with pytest.raises(ValueError, match="two folders are named 'x'"):
        read_reports([a, a])
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "report.json").write_text("[1]")
    with pytest.raises(ValueError, match="not an evaluation report"):
        read_reports([tmp_path / "bad"])
    with pytest.raises(SystemExit) as stop:
        main([str(tmp_path / "empty")])
    assert stop.value.code == 2 and "has no report.json" in capsys.readouterr().err
