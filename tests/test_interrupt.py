"""Ctrl-C is honoured from the first instant of every command (issue #18): exit 130, one line
"pinbiped: interrupted", no traceback, even while trimesh (under yourdfpy) is being imported,
whose ``except BaseException`` would swallow the KeyboardInterrupt."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable

import pytest

from pinbiped.interrupts import import_holding_sigint
from pinbiped.robot import bundled_urdf


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    from pinbiped import Biped, simulate

    d = tmp_path_factory.mktemp("sigint")
    simulate(Biped.from_urdf("compass"), steps=1).save(d / "walk.npz")
    (d / "plain.urdf").write_text(bundled_urdf("compass").read_text())  # no spec beside it: init guesses one
    # the paper's 0.8 s step 100 times (the most a plan takes) and a page written: "plan" is still at
    # work at 1.5 s on a fast machine (a CI run finished the default seven steps sooner)
    step = "[[step]]\nxf = [0.2, -0.2, 0.8, -0.8]\nduration = 0.8\n"
    (d / "long_plan.toml").write_text("start = [0, 0, 0, 0]\n" + step * 100)
    return d


COMMANDS = {
    "robots": ["robots"],
    "simulate": ["simulate", "compass", "--steps", "100000"],
    "analyze": ["analyze", "kneed_torso", "--cycle", "2"],
    "view": ["view", "{d}/walk.npz", "--html", "{d}/view.html"],
    "demo": ["demo", "--out", "{d}/demo"],
    "init": ["init", "{d}/plain.urdf", "--out", "{d}/plain_spec.toml", "--force"],
    "check": ["check", "talos"],
    "urdf": ["urdf", "rimless-wheel", "-o", "{d}/wheel.urdf", "--force"],
    "plan": ["plan", "dgf", "compass", "--plan", "{d}/long_plan.toml", "--html", "{d}/plan.html"],
    "learn": ["learn", "ilc", "compass", "--iterations", "50"],
    "walk": ["walk", "{d}/plain.urdf", "--out", "{d}/walked", "--steps", "1000"],
    "continue": ["continue", "compass", "--over", "slope=0.0:0.09", "--depth", "2", "--brute", "200"],
}


def _interrupt(
    argv: list[str], cwd, *, after: float | None = None, at_import: Callable[[str], bool] | None = None
) -> tuple[int, list[str]]:
    """Run ``python -m pinbiped ARGV`` in ``cwd`` and send it SIGINT ``after`` seconds in, or the
    moment it has imported a module whose name ``at_import`` accepts (it reports its imports,
    -X importtime). Returns its exit code and its stderr's lines but the blank and import-time ones;
    fails if the command ended before the signal (nothing would be tested)."""
    flags = ["-X", "importtime"] if at_import else []
    proc = subprocess.Popen(
        [sys.executable, *flags, "-m", "pinbiped", *argv], cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )
    if at_import:
        for line in proc.stderr:
            if at_import(line.split("|")[-1].strip()):
                break
        else:
            proc.wait(timeout=120)
            pytest.fail(f"{argv} ended without importing the module the interrupt waits for: nothing tested")
    else:
        time.sleep(after)
        if proc.poll() is not None:
            pytest.fail(f"{argv} ended before the interrupt at {after} s: nothing tested")
    os.kill(proc.pid, signal.SIGINT)
    watchdog = threading.Timer(120, proc.kill)  # a command that hangs fails the test (exit -9), not the run
    watchdog.start()
    try:
        rest = proc.stderr.read()  # the stream's own buffer too: what the marker's line read ahead
        proc.wait()
    finally:
        watchdog.cancel()
    return proc.returncode, [x for x in rest.splitlines() if x.strip() and not x.startswith("import time:")]


LONG = {"demo", "plan"}  # still at work at 1.5 s even on the compiled core
CASES = [(c, t) for c in sorted(COMMANDS) if c != "robots" for t in ((0.5, 1.5) if c in LONG else (0.5,))]


@pytest.mark.parametrize(("command", "after"), CASES, ids=[f"{c}-{t}" for c, t in CASES])
def test_sigint_exits_130_with_one_line(command, after, files):
    argv = [a.format(d=files) for a in COMMANDS[command]]
    code, lines = _interrupt(argv, files, after=after)
    assert code == 130, (command, code, lines)
    assert lines[-1:] == ["pinbiped: interrupted"], lines
    assert not any("Traceback" in line for line in lines), lines


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_sigint_as_the_command_starts(command, files):
    """No timing: the signal goes the moment the command line has loaded (an -X importtime line of its parser),
    i.e. while the command parses its arguments and starts its work (``robots`` is over in well
    under a second, too quick for a fixed delay)."""
    argv = [a.format(d=files) for a in COMMANDS[command]]
    assert _interrupt(argv, files, at_import=lambda name: name == "pinbiped.sweep_spec") == (
        130,
        ["pinbiped: interrupted"],
    )  # imported as the parser is built


def test_sigint_while_the_command_line_loads(files):
    """SIGINT while the command line loads, in numpy's import (which would turn a KeyboardInterrupt
    into an ImportError): exit 130. The child reports its imports (-X importtime); the signal goes
    when the first of numpy's modules is in."""
    assert _interrupt(["controllers"], files, at_import=lambda name: "numpy" in name) == (130, ["pinbiped: interrupted"])


def test_a_held_sigint_is_raised_after_the_import(monkeypatch):
    """The mechanism: a SIGINT arriving during the import is held, then raised as KeyboardInterrupt."""
    import importlib

    def slow_import(name):
        os.kill(os.getpid(), signal.SIGINT)  # arrives while "importing"
        time.sleep(0.05)
        return sys  # any module

    monkeypatch.setattr(importlib, "import_module", slow_import)
    with pytest.raises(KeyboardInterrupt):
        import_holding_sigint("a_module_not_yet_imported")
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # handler restored


def test_the_dgf_kernel_loads_with_sigint_held(monkeypatch):
    """numba loading the Eq. 21 kernel's machine code turns a KeyboardInterrupt into a SystemError
    (a CI run caught it: ``plan`` interrupted at 1.5 s ended with a traceback and exit 1). The first
    call runs with SIGINT held: the kernel's result comes back, then the KeyboardInterrupt."""
    from pinbiped.controllers import dgf, dgf_eq21

    calls = []

    class FirstCall:  # a dispatcher with no compiled signature yet, interrupted while it loads
        signatures: list = []

        def __call__(self, *args):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)
            calls.append(args)
            return "result"

    monkeypatch.setattr(dgf_eq21, "eq21", FirstCall())
    with pytest.raises(KeyboardInterrupt):
        dgf._eq21(1, 2)
    assert calls == [(1, 2)]  # the kernel ran to its end before the interrupt was raised


def test_a_wrapped_interrupt_exits_130(monkeypatch, capsys):
    """A Ctrl-C another library wraps in its own exception still ends the command line with 130 and
    the one line; any other exception is not taken for one."""
    from pinbiped import cli
    from pinbiped.controllers import dgf

    def wrapped(*args, **kwargs):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as exc:
            raise SystemError("returned a result with an exception set") from exc

    monkeypatch.setattr(dgf, "run_plan", wrapped)
    assert cli.main(["plan", "dgf", "compass"]) == 130
    assert capsys.readouterr().err.splitlines() == ["pinbiped: interrupted"]

    def plain(*args, **kwargs):
        raise SystemError("a real defect")

    monkeypatch.setattr(dgf, "run_plan", plain)
    with pytest.raises(SystemError, match="a real defect"):
        cli.main(["plan", "dgf", "compass"])


def test_sigint_at_random_moments(tmp_path):
    """A sample of the 200-signal storm (tests/sigint_storm.py): a terminal's Ctrl-C (to the whole
    process group, pool workers too) at a random moment of simulate, learn, sweep and demo, from
    their first module's start through their work: exit 130, the one line as the terminal's last
    (progress bars cleared), no line an uninterrupted run would not print, no traceback, no process
    of the group left, no temporary file. The times are drawn anew each run; the seed is in the message."""
    import random

    import sigint_storm

    seed = random.SystemRandom().randrange(2**32)
    runs = sigint_storm.storm(8, seed, sigint_storm.prepare(tmp_path))
    assert len(runs) == 8 and {r.command for r in runs} == set(sigint_storm.COMMANDS)
    assert [r for r in runs if r.fault] == [], f"seed {seed}"


def test_a_ctrl_c_swallowed_by_a_weakref_callback_is_delivered_again(monkeypatch):
    """Python swallows a KeyboardInterrupt raised in a weakref callback ("Exception ignored in");
    the storm caught `demo` carrying on to exit 0 after one. The command line's hook delivers it
    again to the code that runs on."""
    import weakref

    from pinbiped.interrupts import rescue_swallowed_interrupts

    monkeypatch.setattr(sys, "unraisablehook", sys.unraisablehook)  # restored after the test
    rescue_swallowed_interrupts()

    class Thing:
        pass

    def callback(ref):
        raise KeyboardInterrupt  # as a Ctrl-C arriving while the callback runs

    thing = Thing()
    ref = weakref.ref(thing, callback)
    with pytest.raises(KeyboardInterrupt):
        del thing  # the callback runs, its interrupt is swallowed, then delivered again here
        for _ in range(1000):
            time.sleep(0.001)
    assert ref() is None


def test_a_ctrl_c_a_library_drops_still_ends_the_command_interrupted(tmp_path):
    """The storm once saw `demo` run on to exit 0 after a Ctrl-C that left no trace (some code
    caught and dropped the KeyboardInterrupt). The command line's handler notes every interrupt
    it raises: a command that then returns normally still ends with 130 and the one line."""
    script = (
        "import os, signal, sys, time\n"
        "import pinbiped.cli as cli\n"
        "def dropping(argv):\n"
        "    try:\n"
        "        os.kill(os.getpid(), signal.SIGINT)\n"
        "        time.sleep(1)\n"
        "    except BaseException:\n"
        "        pass  # a library's bare except\n"
        "    print('work done', file=sys.stderr)\n"
        "    return 0\n"
        "cli.main = dropping\n"
        "from pinbiped.__main__ import main\n"
        "sys.exit(main([]))\n"
    )
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 130
    assert proc.stderr.splitlines() == ["work done", "pinbiped: interrupted"]


def test_an_interrupted_continuation_resumes(files):
    """continue --out DIR stopped by Ctrl-C in its work (the brute force's pool included) says its
    journal is kept; --resume then ends with the JSON an uninterrupted run prints."""
    import json

    # 200 brute-force slopes: still at work at 4 s on a fast machine (the journal's line comes from the work)
    argv = ["continue", "compass", "--over", "slope=0.07:0.088", "--depth", "1", "--brute", "200", "--workers", "2", "--json"]
    code, lines = _interrupt([*argv, "--out", f"{files}/cont"], files, after=4.0)
    assert code == 130 and lines[-1].startswith("pinbiped: interrupted") and "journal.jsonl kept" in lines[-1], lines
    assert not any("Traceback" in line for line in lines), lines
    done = subprocess.run([sys.executable, "-m", "pinbiped", *argv, "--out", f"{files}/cont", "--resume"], capture_output=True, text=True)
    whole = subprocess.run([sys.executable, "-m", "pinbiped", *argv, "--out", f"{files}/cont_whole"], capture_output=True, text=True)
    assert done.returncode == whole.returncode == 0, (done.stderr, whole.stderr)
    a, b = json.loads(done.stdout), json.loads(whole.stdout)
    a.pop("files"), b.pop("files")
    assert a == b


def test_a_ctrl_c_inside_the_parquet_writer_leaves_nothing_to_print_later(tmp_path, monkeypatch):
    """A Ctrl-C while pyarrow closes a sweep part (CI's storm caught it): the part is not written,
    and the writer left open must not write, when it is collected, to a file already closed
    ("Exception ignored in ParquetWriter.__del__ ... write to closed file" after the one line)."""
    import gc

    import pyarrow.parquet as pq

    from pinbiped.sweep import evaluate_chunk, parse_sweep
    from pinbiped.sweep_store import part_path, write_part

    spec = parse_sweep({"robot": "compass", "steps": 2, "chunk": 2, "axes": {"x0.0": [-0.3, -0.25, 2]}})
    rows = evaluate_chunk(spec, 0, list(spec.chunks())[0][1])
    close = pq.ParquetWriter.close
    calls = []

    def interrupted_once(self):
        calls.append(1)
        if len(calls) == 1:
            raise KeyboardInterrupt
        return close(self)

    monkeypatch.setattr(pq.ParquetWriter, "close", interrupted_once)
    unraisable = []
    monkeypatch.setattr(sys, "unraisablehook", unraisable.append)
    with pytest.raises(KeyboardInterrupt):
        write_part(tmp_path, spec, 0, rows)
    gc.collect()
    assert len(calls) >= 1 and unraisable == []
    assert not part_path(tmp_path, 0).exists() and list(tmp_path.iterdir()) == []
