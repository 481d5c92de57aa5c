"""User errors of the entry points (``python -m sim``, ``sim.research.evaluate``, ``fpga.build``,
and the make targets that call them): one line on stderr naming the bad value, exit status 2, no
traceback, before any run starts (`sim.cli`)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


def _run(args, **kw):
    return subprocess.run(args, cwd=REPO, capture_output=True, text=True, timeout=120, **kw)


def _one_line(proc, *words, make=False):
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert "Traceback" not in proc.stderr and "Traceback" not in proc.stdout
    lines = proc.stderr.strip().splitlines()
    if make:       # make adds its own "make: *** [...] Error 2" ("make[1]: ***" under make)
        lines = [ln for ln in lines if not re.match(r"make(\[\d+\])?: \*\*\*", ln)]
    assert len(lines) == 1, proc.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


@pytest.fixture(scope="module")
def bad_arenas(tmp_path_factory):
    d = tmp_path_factory.mktemp("arenas")
    (d / "latin1.json").write_bytes(b'{"description": "caf\xe9"}')
    (d / "broken.json").write_text('{"walls": [')
    (d / "empty.json").write_text('{}')
    return d


DURATIONS = ["-5", "0", "inf", "-inf", "nan", "ten"]


def _main(main, argv, capsys):
    """An entry point's main() in this process: its SystemExit, as a finished process."""
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(argv)
    out, err = capsys.readouterr()
    return subprocess.CompletedProcess(argv, exc.value.code, out, err)


def _sim(argv, capsys):
    from sim.__main__ import main
    return _main(main, argv, capsys)


def _evaluate(argv, capsys):
    from sim.research.evaluate import main
    return _main(main, argv, capsys)


@pytest.mark.parametrize("value", DURATIONS)
def test_durations(value, capsys):
    for entry in (_sim, _evaluate):
        _one_line(entry([f"--duration={value}"], capsys), "--duration", repr(value))


def test_sim_arenas(bad_arenas, capsys):
    _one_line(_sim(["--arena", "exp9"], capsys), "'exp9'", "exp1")
    for name, word in (("latin1.json", "not UTF-8"), ("broken.json", "not valid JSON"),
                       ("empty.json", "missing key"), ("nowhere.json", "does not exist")):
        path = str(bad_arenas / name)
        _one_line(_sim(["--arena", path], capsys), path, word)


def test_arena_loader_names_a_non_utf8_file(bad_arenas):
    from sim.world.arena import load_arena
    path = bad_arenas / "latin1.json"
    with pytest.raises(ValueError, match=f"{path}.*not UTF-8"):
        load_arena(path)


def test_unwritable_out_is_refused_before_the_run(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    out = str(blocker / "sub")               # under a regular file: cannot be a folder
    # a run of a day of model time: an error at once shows the check comes first
    _one_line(_sim(["--duration", "86400", "--out", out], capsys), "--out", out)
    _one_line(_evaluate(["--out", out], capsys), "--out", out)
    # the run's own folder, out/<arena>-<backend>, taken by a file
    (tmp_path / "exp1-golden").write_text("")
    _one_line(_sim(["--out", str(tmp_path)], capsys), "exp1-golden")


def test_other_arguments(capsys):
    _one_line(_sim(["--backend", "boards"], capsys), "'boards'")
    _one_line(_sim(["--period-ms", "0"], capsys), "'0'")
    _one_line(_sim(["--turn-rate", "inf"], capsys), "'inf'")
    _one_line(_evaluate(["--jobs", "-1"], capsys), "'-1'")


def test_board_backend_without_a_port(monkeypatch, capsys):
    monkeypatch.setenv("SNN_BOARD_PORT", "/dev/no-such-tty")
    _one_line(_sim(["--backend", "board"], capsys), "/dev/no-such-tty")
    monkeypatch.setenv("SNN_BOARD_PORT", "")
    _one_line(_sim(["--backend", "board"], capsys), "SNN_BOARD_PORT")


def test_bitstream_arguments(capsys):
    from fpga.build import main
    _one_line(_main(main, ["--board", "nexys"], capsys), "'nexys'")
    _one_line(_main(main, ["--board", "ulx3s", "--lanes", "3"], capsys), "'3'")


def test_processes_and_make_targets(bad_arenas):
    """The same errors end to end: a process of its own, through make (which adds its line)."""
    _one_line(_run([sys.executable, "-m", "sim", "--duration=-5"]), "'-5'")
    make = ["make", "-s", "--no-print-directory"]
    _one_line(_run(make + ["sim", "ARENA=" + str(bad_arenas / "latin1.json")]), "not UTF-8",
              make=True)
    _one_line(_run(make + ["evaluate", "DURATION=inf"]), "'inf'", make=True)
    _one_line(_run(make + ["bitstream", "BOARD=nexys"]), "'nexys'", make=True)
