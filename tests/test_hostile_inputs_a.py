"""Issue 17, hostile inputs (part a): nothing lost, nothing hung, nothing wrong passed as a success.

Items 1, 2, 3, 4, 7, 8, 11, 12, 15, 19, 20, 21 and the plot decisions (a figure honours its extension; no folder
is created at the filesystem root). Each test names its item. Tests that could hang or exhaust memory on a broken
build run the command in a child with a timeout and an address-space limit; listeners are 127.0.0.1 only and stop
themselves; every child is killed and every file lives in ``tmp_path``.
"""

from __future__ import annotations

import concurrent.futures as cf
import fcntl
import json
import os
import resource
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from ocp import CollocationOptions, IpoptSettings, solve
from ocp.atomic import write_text_atomic
from problems.cli import main
from problems.min_time import min_time_extension
from problems.studies import sweep as sweep_module
from problems.studies.grid import point_key
from problems.studies.spec import StudySpec
from problems.studies.sweep import CONFIG, JOURNAL, run_sweep
from problems.studies.sweep_workers import read_done

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
CHILD_MEMORY = 4 << 30
"""Address-space limit of a child command (bytes): a broken build allocating exabytes fails fast instead."""

SWEEP = ["sweep", "min-time", "--model", "minimal", "--nodes", "10", "--no-progress"]
"""A one-point-per-value sweep on the smallest model (the refusals tested here happen before any solve)."""


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (CHILD_MEMORY, CHILD_MEMORY))


def _kneeocp(args: list[str], timeout: float, cwd: Path) -> subprocess.CompletedProcess[str]:
    """``python -m problems ARGS`` in a child (own session, memory-limited), killed with its group on timeout."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "problems", *args],
        cwd=cwd,
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=_limit_memory,
    )
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        pytest.fail(f"kneeocp {' '.join(args)} still running after {timeout} s: {err[-300:]}")
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


@pytest.fixture(scope="module")
def solution_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("solution") / "sol.npz"
    sol = solve(min_time_extension("minimal"), CollocationOptions(n_intervals=20, ipopt=IpoptSettings(print_level=0)))
    sol.save(str(path))
    return path


# ---------------------------------------------------------------------------------------------- item 1, item 21


@pytest.mark.slow
def test_item1_replay_output_equal_to_its_input_is_refused(solution_file, tmp_path, capsys):
    same = tmp_path / "same.npz"
    same.write_bytes(solution_file.read_bytes())
    before = same.read_bytes()
    assert main(["replay", str(same), "--json", str(same)]) == 2
    assert "--json" in capsys.readouterr().err
    link = tmp_path / "link.npz"
    os.link(same, link)  # a hard link is the same file under another name
    assert main(["replay", str(same), "--plot", str(tmp_path / "x.png"), "--json", str(link)]) == 2
    assert same.read_bytes() == before
    assert not (tmp_path / "x.png").exists(), "nothing written once one output is refused"


@pytest.mark.parametrize(
    "outputs",
    [
        ["--save", "X.npz", "--json", "X.npz"],
        ["--json", "X.png", "--plot", "X.png"],
        ["--save", "d/../X", "--json", "X"],
    ],
)
def test_item1_solve_outputs_that_collide_are_refused_before_the_solve(outputs, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["solve", "min-time", "--model", "minimal", "--quiet", *outputs]) == 2
    printed = capsys.readouterr()
    assert "same file" in printed.err and outputs[0] in printed.err and outputs[2] in printed.err
    assert printed.out == "", "refused before solving (a solve prints its record)"
    assert list(tmp_path.iterdir()) == []


def test_item21_output_that_is_a_folder_names_the_users_path_before_the_solve(tmp_path, capsys):
    folder = tmp_path / "adir"
    folder.mkdir()
    assert main(["solve", "min-time", "--model", "minimal", "--quiet", "--json", str(folder)]) == 2
    printed = capsys.readouterr()
    assert printed.err.strip() == f"kneeocp: error: --json {folder}: is a folder, not a file"
    assert printed.out == "" and list(folder.iterdir()) == []  # refused before the solve


def test_item21_output_in_a_folder_that_cannot_be_written_is_refused(tmp_path, capsys):
    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    assert main(["solve", "min-time", "--quiet", "--json", str(plain / "sub" / "x.json")]) == 2
    assert f"--json {plain / 'sub' / 'x.json'}: {plain} is not a folder" in capsys.readouterr().err
    # /proc takes no new files, not even from root
    assert main(["solve", "min-time", "--quiet", "--json", "/proc/kneeocp-test/x.json"]) == 2
    err = capsys.readouterr().err
    assert "--json /proc/kneeocp-test/x.json: cannot write in /proc" in err and ".tmp" not in err


def test_item21_atomic_write_errors_name_the_target_not_the_temporary_file(tmp_path):
    with pytest.raises(IsADirectoryError) as info:
        write_text_atomic(tmp_path, "x")
    assert info.value.filename == str(tmp_path)
    assert list(tmp_path.iterdir()) == [], "no temporary file left behind"


# ------------------------------------------------------------------------------------------------ plot decisions


@pytest.mark.parametrize(("suffix", "magic"), [(".png", b"\x89PNG"), (".pdf", b"%PDF"), (".svg", b"<?xml")])
def test_plot_file_is_written_in_the_format_its_extension_names(suffix, magic, tmp_path):
    from matplotlib.figure import Figure

    from problems.plots.save import save_figure

    fig = Figure()
    fig.subplots().plot([0, 1], [0, 1])
    path = save_figure(fig, tmp_path / f"fig{suffix}")
    assert path.read_bytes().startswith(magic)


def test_plot_with_an_unknown_extension_is_refused_before_the_solve(tmp_path, capsys):
    assert main(["solve", "min-time", "--quiet", "--plot", str(tmp_path / "fig.jpg")]) == 2
    assert "--plot" in capsys.readouterr().err and list(tmp_path.iterdir()) == []


def test_plot_in_a_missing_folder_at_the_filesystem_root_is_refused(capsys):
    folder = Path("/kneeocp-hostile-test-missing")
    assert not folder.exists()
    assert main(["solve", "min-time", "--quiet", "--plot", str(folder / "fig.png")]) == 2
    assert f"folder {folder} does not exist" in capsys.readouterr().err
    assert not folder.exists()


def test_missing_folders_below_an_existing_one_are_still_created(tmp_path):
    from problems.cli.outputs import check_outputs

    check_outputs({"--json": tmp_path / "a" / "b" / "x.json"})  # no error: the writer creates a/b
    assert list(tmp_path.iterdir()) == [], "the check itself writes nothing"


# ----------------------------------------------------------------------------------------------- sweep journals

POINT = {"Bm": 0.0}
"""The one grid point of the journal tests (``--vary Bm=0:0:1``)."""


def _journal_with_a_point(out: Path, with_config: bool = True) -> str:
    """``OUT/points.jsonl`` holding one finished point (as a sweep of ``--vary Bm=0:0:1`` writes it)."""
    out.mkdir(parents=True, exist_ok=True)
    text = json.dumps({"_key": point_key(POINT), **POINT, "success": True, "status": "Solve_Succeeded"}) + "\n"
    (out / JOURNAL).write_text(text)
    if with_config:
        (out / CONFIG).write_text("{}")
    return text


def test_item2_journal_with_points_is_not_deleted_without_resume_or_overwrite(tmp_path, capsys):
    out = tmp_path / "sweep"
    text = _journal_with_a_point(out)
    assert main([*SWEEP, "--vary", "Bm=0:0:1", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert f"{out / JOURNAL} holds 1 finished points" in err and "--overwrite" in err
    assert (out / JOURNAL).read_text() == text


def test_item2_second_sweep_into_a_locked_folder_is_refused(tmp_path, capsys):
    out = tmp_path / "sweep"
    text = _journal_with_a_point(out)
    with open(out / "sweep.lock", "w") as holder:  # the first sweep, still running
        holder.write("pid 12345\n")
        holder.flush()
        fcntl.flock(holder.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        assert main([*SWEEP, "--vary", "Bm=0:0:1", "--out", str(out), "--overwrite"]) == 1
    err = capsys.readouterr().err
    assert "another sweep is writing this folder (pid 12345)" in err
    assert (out / JOURNAL).read_text() == text and (out / CONFIG).read_text() == "{}"


def test_item2_resume_and_overwrite_exclude_each_other(tmp_path, capsys):
    assert main([*SWEEP, "--vary", "Bm=0:0:1", "--out", str(tmp_path), "--resume", "--overwrite"]) == 2


class _InlineExecutor:
    """The sweep's executor run in this process (``submit`` solves at once), so journal tests spawn nothing."""

    def __call__(self, workers: int, scheduler: object, timeout: float = 0.0):
        def submit(fn, *args):
            fut: cf.Future = cf.Future()
            fut.set_result(fn(*args))
            return fut

        return submit, lambda futs: set(futs), lambda: None


def _fake_point(spec, model, point, warm):
    return {**point, "success": True, "status": "Solve_Succeeded", "objective": 0.25 + point["Bm"]}, None


@pytest.fixture()
def inline_sweep(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sweep_module, "executor", _InlineExecutor())
    monkeypatch.setattr(sweep_module, "solve_point", _fake_point)


def test_item2_overwrite_discards_the_earlier_points(tmp_path, inline_sweep):
    _journal_with_a_point(tmp_path)
    rows = run_sweep(StudySpec(nodes=10), "minimal", [("Bm", [0.0, 1.0])], tmp_path, overwrite=True, progress=False)
    assert [r["objective"] for r in rows] == [0.25, 1.25]
    assert len((tmp_path / JOURNAL).read_text().splitlines()) == 2


_HALF_WRITER = """
import json, os, sys, time
path, first, second = sys.argv[1], sys.argv[2], sys.argv[3]
with open(path, "a") as fh:
    fh.write(first + "\\n")
    fh.write(second[: len(second) // 2])  # killed here, mid-line
    fh.flush()
    os.fsync(fh.fileno())
    time.sleep(60)
"""


def test_item3_resume_after_a_write_cut_mid_line_records_the_next_point(tmp_path, inline_sweep):
    spec, varies = StudySpec(nodes=10), [("Bm", [0.0, 1.0, 2.0])]
    run_sweep(spec, "minimal", varies, tmp_path, workers=1, progress=False)  # the sweep and its config, in order
    journal = tmp_path / JOURNAL
    records = journal.read_text().splitlines()
    journal.unlink()
    writer = subprocess.Popen([sys.executable, "-c", _HALF_WRITER, str(journal), records[0], records[1]])
    try:
        deadline = time.time() + 30
        while time.time() < deadline and not (journal.exists() and len(journal.read_bytes()) > len(records[0]) + 1):
            time.sleep(0.02)
    finally:
        writer.kill()
        writer.wait(timeout=10)
    assert not journal.read_bytes().endswith(b"\n"), "the writer was killed mid-line"
    assert list(read_done(journal)) == [point_key({"Bm": 0.0})]
    rows = run_sweep(spec, "minimal", varies, tmp_path, workers=1, resume=True, progress=False)
    assert [r["objective"] for r in rows] == [0.25, 1.25, 2.25]
    lines = journal.read_text().splitlines()
    assert [json.loads(line)["Bm"] for line in lines] == [0.0, 1.0, 2.0], "every finished point durably recorded"


def test_item7_resume_without_the_sweep_config_is_refused(tmp_path, capsys):
    text = _journal_with_a_point(tmp_path, with_config=False)
    assert main([*SWEEP, "--vary", "Bm=0:0:1", "--out", str(tmp_path), "--resume"]) == 1
    err = capsys.readouterr().err
    assert f"{tmp_path / JOURNAL}: --resume without {CONFIG}" in err
    assert (tmp_path / JOURNAL).read_text() == text and not (tmp_path / "sweep.csv").exists()


@pytest.mark.parametrize(("line", "says"), [("[1]", "not a sweep record"), ("{}", "not a sweep record")])
def test_item19_journal_line_that_is_not_a_record_is_named(line, says, tmp_path, capsys):
    (tmp_path / JOURNAL).write_text(line + "\n")
    (tmp_path / CONFIG).write_text("{}")
    assert main([*SWEEP, "--vary", "Bm=0:0:1", "--out", str(tmp_path), "--resume"]) == 1
    assert f"{tmp_path / JOURNAL} line 1: {says}" in capsys.readouterr().err


# ------------------------------------------------------------------------------------------- item 8 exit codes


def test_item8_grid_points_invalid_with_set_are_a_usage_error_before_any_file(tmp_path, capsys):
    out = tmp_path / "sweep"
    args = [*SWEEP, "--set", "kti=100000", "--vary", "kt=50000:700000:2", "--out", str(out)]
    assert main(args) == 2
    assert "--vary point kt=50000 with --set: KneeParameters.kt must be > kti" in capsys.readouterr().err
    assert not out.exists()


def test_item8_points_failed_outside_the_solver_exit_1(tmp_path, capsys, monkeypatch):
    def crashed(*args, **kwargs):
        return [{"Bm": 0.0, "success": False, "status": "RuntimeError", "message": "boom", "point_error": True}]

    monkeypatch.setattr("problems.cli.studies.run_sweep", crashed)
    monkeypatch.setattr("problems.plots.sweeps.plot_sweep", lambda *a: None)
    assert main([*SWEEP, "--vary", "Bm=0:0:1", "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert "1 point(s) failed for a reason that is not the solver, first at Bm=0: failed: boom (RuntimeError)" in err


def test_item8_exit_codes_are_documented_in_the_sweep_help(capsys):
    assert main(["sweep", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    for words in ("exit status: 0", "1 some point failed", "2 bad options", "--overwrite", "--max-points"):
        assert words in text
    readme = " ".join((ROOT / "README.md").read_text().lower().split())
    assert "sweep exit status" in readme


# ------------------------------------------------------------------------------------------------ item 12 grid


@pytest.mark.slow
def test_item12_huge_vary_count_is_refused_at_once(tmp_path):
    res = _kneeocp([*SWEEP, "--vary", "Bm=0:500:100000000", "--out", str(tmp_path / "s")], 60, tmp_path)
    assert res.returncode == 2, res.stderr  # _kneeocp's own timeout would have raised if it hung
    assert "--vary Bm: COUNT 100000000 is more than 10000 points" in res.stderr
    assert not (tmp_path / "s").exists()


def test_item12_grid_product_is_bounded_and_max_points_allows_more(tmp_path, capsys):
    args = [*SWEEP, "--vary", "Bm=0:1:3", "--vary", "Fmax=3000:3913:3", "--out", str(tmp_path / "s")]
    assert main([*args, "--max-points", "8"]) == 2
    assert "the grid has 9 points, more than --max-points 8" in capsys.readouterr().err
    assert main([*SWEEP, "--vary", "Bm=0:1:3", "--max-points", "2", "--out", str(tmp_path / "s")]) == 2
    assert not (tmp_path / "s").exists()


# ---------------------------------------------------------------------------------------- items 4, 11, 20: Dask


class _Listener:
    """A 127.0.0.1 TCP listener for one test: accepts, then stays silent or sends ``greeting``; stops itself."""

    def __init__(self, greeting: bytes | None, lifetime: float = 60.0) -> None:
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.greeting, self.deadline, self.conns = greeting, time.time() + lifetime, []
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self) -> None:
        while not self.stop.is_set() and time.time() < self.deadline:
            try:
                conn, _ = self.sock.accept()
            except TimeoutError:
                continue
            self.conns.append(conn)
            if self.greeting is not None:
                conn.sendall(self.greeting)
        for conn in self.conns:
            conn.close()
        self.sock.close()

    def close(self) -> None:
        self.stop.set()
        self.thread.join(timeout=5)


@pytest.fixture()
def listener(request: pytest.FixtureRequest) -> Iterator[_Listener]:
    srv = _Listener(request.param)
    yield srv
    srv.close()


def _closed_port() -> int:
    with socket.create_server(("127.0.0.1", 0)) as s:
        return s.getsockname()[1]


@pytest.mark.slow
@pytest.mark.parametrize("listener", [None], indirect=True)
def test_item11_scheduler_that_never_answers_times_out_and_says_so(listener, tmp_path):
    address = f"127.0.0.1:{listener.port}"
    args = [*SWEEP, "--vary", "Bm=0:0:1", "--out", str(tmp_path / "s"), "--scheduler", address]
    res = _kneeocp([*args, "--scheduler-timeout", "1"], 60, tmp_path)  # raises if it hangs past 60 s
    assert res.returncode == 1, res.stderr
    assert f"--scheduler {address}: accepted the connection but sent nothing within 1 s" in res.stderr
    assert "not a Dask scheduler" in res.stderr
    assert not (tmp_path / "s").exists(), "nothing written"


HTTP_REPLY = b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\nConnection: close\r\n\r\n"


@pytest.mark.slow
@pytest.mark.parametrize("listener", [HTTP_REPLY, b"SSH-2.0-OpenSSH_9.6\r\n"], indirect=True)
def test_item20_scheduler_address_of_another_service_names_what_answered(listener, tmp_path):
    address = f"127.0.0.1:{listener.port}"
    args = [*SWEEP, "--vary", "Bm=0:0:1", "--out", str(tmp_path / "s"), "--scheduler", address]
    res = _kneeocp([*args, "--scheduler-timeout", "5"], 60, tmp_path)
    assert res.returncode == 1, res.stderr
    first_line = listener.greeting.split(b"\r\n")[0]
    assert f"--scheduler {address}: answered {first_line!r}: not a Dask scheduler" in res.stderr
    assert "Traceback" not in res.stderr


@pytest.mark.slow
def test_item4_unreachable_scheduler_touches_no_file(tmp_path, capsys):
    pytest.importorskip("distributed")
    out = tmp_path / "sweep"
    text = _journal_with_a_point(out)
    address = f"127.0.0.1:{_closed_port()}"
    args = [*SWEEP, "--vary", "Bm=0:0:1", "--out", str(out), "--scheduler", address, "--scheduler-timeout", "2"]
    assert main(args) == 1  # without --resume: the journal is refused first
    assert main([*args, "--overwrite"]) == 1  # with --overwrite: the connection is tried before any file
    err = capsys.readouterr().err
    assert f"--scheduler {address}: cannot connect" in err
    assert (out / JOURNAL).read_text() == text and (out / CONFIG).read_text() == "{}"
    assert sorted(p.name for p in out.iterdir()) == sorted([JOURNAL, CONFIG])


# ------------------------------------------------------------------------------------------ item 15: workers


def _children(pid: int) -> set[int]:
    """Live (non-zombie) processes whose parent is ``pid``."""
    found = set()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            found.add(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.slow
def test_item15_workers_exit_when_the_sweep_is_killed(tmp_path):
    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "problems", *SWEEP, "--vary", "Bm=0:750:6", "--workers", "2", "--out", str(out)]
    proc = subprocess.Popen(
        cmd, cwd=tmp_path, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    workers: set[int] = set()
    try:
        deadline = time.time() + 120
        while time.time() < deadline and len(workers) < 2:
            workers |= _children(proc.pid)
            time.sleep(0.1)
        assert len(workers) >= 2, "the sweep started its workers"
        for _ in range(10):  # the workers are up and solving; the resource tracker is among the children too
            time.sleep(0.1)
            workers |= _children(proc.pid)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        deadline = time.time() + 30
        while time.time() < deadline and any(_alive(w) for w in workers):
            time.sleep(0.2)
        left = [w for w in workers if _alive(w)]
        assert not left, f"workers {left} outlived the killed sweep"
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait(timeout=10)


def test_item1_simulate_and_track_outputs_that_collide_are_refused(tmp_path, capsys):
    # the same check as solve and replay: before any work, one line naming both options, nothing written
    from problems.cli import main

    same = tmp_path / "x.out"
    assert main(["simulate", "--model", "minimal", "--json", str(same), "--csv", str(same)]) == 2
    assert "--json and --csv are the same file" in capsys.readouterr().err and not same.exists()
    data = tmp_path / "motion.csv"
    data.write_text("t,phi\n0,1.5707963\n0.01,1.57\n0.02,1.56\n")
    assert main(["track", "--model", "minimal", "--data", str(data), "--json", str(data), "--quiet"]) == 2
    assert "is the input --data" in capsys.readouterr().err and data.read_text().startswith("t,phi")
