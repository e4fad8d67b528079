"""Cases and runs from Python against `fe2dem run`: the same case must write
the same files byte for byte (CSV outputs carry no wall time or host), a
stopped run must resume to the uninterrupted result, and case errors carry
the CLI's message with the key and line."""

import _thread
import signal
import threading

import numpy as np
import pytest

import fe2dem
from conftest import CELL_A

COMPARED = ["global.csv", "gauss/step_0001.csv", "gauss/step_0002.csv", "history/gp_3.csv"]  # gp 3: nearest to the history point


def same_files(a, b, names):
    for n in names:
        assert (a / n).read_bytes() == (b / n).read_bytes(), f"{n} differs"


def test_run_writes_the_clis_files(cli, tiny_case, tmp_path):
    case = tiny_case(steps=2)
    cli("run", case, "--out", tmp_path / "cli", "--no-report")
    seen = []
    r = fe2dem.run(fe2dem.Case.from_toml(case), out=tmp_path / "py", threads=1,
                   progress=seen.append)
    same_files(tmp_path / "cli", tmp_path / "py", COMPARED)
    assert [s["step"] for s in seen] == [1, 2] and seen[0]["total"] == 2
    g = r.global_table()
    assert list(g) == (tmp_path / "py" / "global.csv").read_text().split("\n")[0].split(",")
    assert g["step"].tolist() == [1, 2] and g["step"].dtype == np.int64
    assert np.array_equal(g["q"], [s["q"] for s in seen])
    assert r.global_ is not None and list(r.global_) == list(g)
    f = r.fields(2)
    assert len(f["g"]) == 4 and {"x", "y", "porosity", "q"} <= set(f)
    assert r.field_steps() == [1, 2] and r.history_points() == [3]
    assert len(r.history(3)["step"]) == 2
    with pytest.raises(ValueError, match="fields\\(7\\)"):
        r.fields(7)
    # A folder holding a run is refused, as by the CLI.
    with pytest.raises(fe2dem.InputError, match="--resume|resume"):
        fe2dem.run(case, out=tmp_path / "py")


def test_dict_case_is_the_file_case(tiny_case):
    tomllib = pytest.importorskip("tomllib", reason="tomllib is Python >= 3.11")
    path = tiny_case(steps=2)
    table = tomllib.loads(path.read_text())
    c = fe2dem.Case(table)
    f = fe2dem.Case.from_toml(path)
    assert c.to_toml() == f.to_toml()
    assert c.name == "tiny" and c.steps == 2 and c.source == "case dict"


def test_callback_stop_keeps_the_checkpoint_and_resumes_identically(cli, tiny_case, tmp_path):
    case = tiny_case(steps=3)
    cli("run", case, "--out", tmp_path / "cli", "--no-report")

    def stop_after_first(s):
        if s["step"] == 1:
            raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        fe2dem.run(case, out=tmp_path / "py", progress=stop_after_first)
    assert (tmp_path / "py" / "checkpoint.bin").is_file()
    assert len(fe2dem.Run(tmp_path / "py").global_table()["step"]) == 1
    fe2dem.run(case, out=tmp_path / "py", resume=True)
    same_files(tmp_path / "cli", tmp_path / "py",
               COMPARED + ["gauss/step_0003.csv"])


def test_ctrl_c_stops_cleanly(cli, tiny_case, tmp_path):
    """Ctrl-C as the signal (not an exception of the callback): the run stops
    after the load step in progress, KeyboardInterrupt is raised, and --resume
    finishes it to the CLI's files. The first step's callback waits until the
    timer thread has sent the signal, so that it lands while the run is under
    way on any machine (a timer alone raced a fast run: on an idle machine the
    10 steps took 0.1 s and the signal came after them)."""
    n = 10
    case = tiny_case(steps=n)
    cli("run", case, "--out", tmp_path / "cli", "--no-report")
    started = threading.Event()
    sent = threading.Event()

    def progress(s):
        started.set()
        sent.wait(30)

    def interrupt():
        if started.wait(30):
            _thread.interrupt_main()
            sent.set()

    # A process started in the background inherits SIGINT ignored, and then
    # interrupt_main does nothing: install Python's own handler for the test.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Thread(target=interrupt)
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            fe2dem.run(case, out=tmp_path / "py", progress=progress)
    finally:
        timer.join()
        signal.signal(signal.SIGINT, previous)
    done = len(fe2dem.Run(tmp_path / "py").global_table()["step"])
    assert 1 <= done <= n
    assert (tmp_path / "py" / "checkpoint.bin").is_file()
    log = (tmp_path / "py" / "run.log").read_text()
    assert done == n or "stopped after load step" in log
    if done < n:
        fe2dem.run(case, out=tmp_path / "py", resume=True)
    same_files(tmp_path / "cli", tmp_path / "py", COMPARED + [f"gauss/step_{n:04d}.csv"])


def test_case_errors_carry_key_and_line(tiny_case, tmp_path):
    path = tiny_case()
    text = path.read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("nx = 1", "nx = 0"))
    with pytest.raises(fe2dem.CaseError) as e:
        fe2dem.Case.from_toml(bad)
    line = text.split("\n").index("nx = 1") + 1
    assert e.value.key == "specimen.nx" and e.value.line == line
    assert f"line {line}" in str(e.value) and "1..=1000" in str(e.value)
    bad.write_text(text.replace("nx = 1", "nxx = 1"))
    with pytest.raises(fe2dem.CaseError) as e:
        fe2dem.Case.from_toml(bad)
    assert "nxx" in str(e.value) and e.value.line == line
    # The same checks for a dict, without a line.
    tomllib = pytest.importorskip("tomllib", reason="tomllib is Python >= 3.11")
    table = tomllib.loads(text)
    table["specimen"]["nx"] = 0
    with pytest.raises(fe2dem.CaseError) as e:
        fe2dem.Case(table)
    assert e.value.key == "specimen.nx" and e.value.line is None
    assert "line" not in str(e.value) and "1..=1000" in str(e.value)
    table["specimen"]["nx"] = 1
    table["loading"]["strain_per_step"] = float("nan")
    with pytest.raises(fe2dem.CaseError, match="strain_per_step"):
        fe2dem.Case(table)
    table["loading"]["strain_per_step"] = object()
    with pytest.raises(fe2dem.CaseError, match="loading.strain_per_step"):
        fe2dem.Case(table)
    del table["cell"]
    table["loading"]["strain_per_step"] = 1e-3
    with pytest.raises(fe2dem.CaseError) as e:
        fe2dem.Case(table)
    assert str(e.value).count("case dict") == 1 and "[cell] table" in str(e.value)
    with pytest.raises(ValueError, match="case"):
        fe2dem.run(42)
    with pytest.raises(ValueError, match="threads"):
        fe2dem.run(path, out=tmp_path / "x", threads=0)
    with pytest.raises(ValueError, match="progress"):
        fe2dem.run(path, out=tmp_path / "x", progress=3)
