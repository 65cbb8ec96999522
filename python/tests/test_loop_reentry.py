"""A law (or callback) that reads or steps its own Loop gets an exception, never a hang; Ctrl-C
interrupts a long run_until (issue 24, item 3).

Each test that could hang runs the loop in a child process with a timeout far above what it
needs (a hang fails the test instead of stopping the suite).
"""

import subprocess
import sys
import textwrap

import pytest

import avsim
from conftest import REPO, SCENARIOS

STEP = SCENARIOS / "paper_step.toml"
BUSY = "the Loop is running"


def in_child(code: str, timeout_s: float = 120.0) -> subprocess.CompletedProcess:
    """Runs `code` (with avsim imported and STEP the paper step scenario) in a fresh Python."""
    # Python's own Ctrl-C handler, even when this test runs where SIGINT is ignored (a
    # background job of a shell without job control starts with it ignored, and Python then
    # keeps it so)
    prelude = (
        "import avsim, signal, os, sys, threading\n"
        "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
        f"STEP = {str(STEP)!r}\n"
    )
    return subprocess.run(
        [sys.executable, "-c", prelude + textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=timeout_s,
        # not python/, where the source package (without the extension) would shadow avsim
        cwd=REPO,
    )


@pytest.mark.parametrize(
    "touch",
    ["lp.time_s", "lp.pose", "lp.step()", "lp.result()", "lp.run_until(0.2)", "lp.frame_stats()"],
)
def test_a_law_that_touches_its_own_loop_gets_a_runtime_error(touch):
    # The case: in the same process, within the test's own timeout of the child.
    p = in_child(
        f"""
        lp = None
        def law(a):
            {touch}
            return None
        lp = avsim.Loop(STEP, law=law)
        try:
            lp.run_until(0.5)
        except RuntimeError as e:
            print("raised:", e)
        # the loop is usable again afterwards, where the law stopped it
        print("time", lp.time_s)
        """
    )
    assert p.returncode == 0, p.stderr
    assert f"raised: {BUSY}" in p.stdout, p.stdout
    assert "cannot read or step its own Loop" in p.stdout
    t = float(p.stdout.split("time")[1])
    assert 0.0 < t < 0.5


def test_a_law_reading_its_loop_from_step_gets_a_runtime_error():
    seen, calls = [], [0]

    def law(a):
        calls[0] += 1
        try:
            lp.time_s
        except RuntimeError as e:
            seen.append(str(e))
        return None

    lp = avsim.Loop(STEP, set={"duration_s": 0.5}, law=law)
    while lp.step():
        pass
    # caught inside the law, so the run went on to its end; every call's read was refused
    assert calls[0] > 0 and len(seen) == calls[0]
    assert all(BUSY in s for s in seen)
    assert lp.finished


def test_a_tick_callback_stepping_its_loop_gets_a_runtime_error():
    class Law:
        def update(self, a):
            return None

        def tick(self, t_s, pose):
            lp.step()

    lp = avsim.Loop(STEP, law=Law())
    with pytest.raises(RuntimeError, match=BUSY):
        lp.run_until(0.1)


def test_ctrl_c_interrupts_a_long_run_until_of_a_builtin_law():
    # A run of 1e5 simulated seconds (1e8 steps: many seconds at any speed). A thread waits
    # until the loop is running (its own reads are refused), then sends SIGINT: no delay is
    # measured, the interruption comes at a point the test sees.
    p = in_child(
        """
        lp = avsim.Loop(STEP, set={"duration_s": 1e5, "log.every_n_steps": 100000})
        def interrupt():
            while True:
                try:
                    lp.time_s
                except RuntimeError:
                    os.kill(os.getpid(), signal.SIGINT)
                    return
        threading.Thread(target=interrupt, daemon=True).start()
        try:
            lp.run_until(1e5)
            print("not interrupted")
        except KeyboardInterrupt:
            print("interrupted at", lp.time_s)
        """
    )
    assert p.returncode == 0, p.stderr
    assert "interrupted at" in p.stdout, p.stdout
    assert float(p.stdout.split("interrupted at")[1]) < 1e5


def test_ctrl_c_interrupts_a_long_run_until_of_a_python_law():
    # the law itself sends SIGINT at its 5th call: KeyboardInterrupt out of run_until
    p = in_child(
        """
        calls = [0]
        def law(a):
            calls[0] += 1
            if calls[0] == 5:
                signal.raise_signal(signal.SIGINT)
            return None
        lp = avsim.Loop(STEP, set={"duration_s": 1e5, "log.every_n_steps": 100000}, law=law)
        try:
            lp.run_until(1e5)
            print("not interrupted")
        except KeyboardInterrupt:
            print("interrupted after", calls[0], "calls at", lp.time_s)
        """
    )
    assert p.returncode == 0, p.stderr
    assert "interrupted after 5 calls" in p.stdout, p.stdout


def test_a_loop_is_readable_between_calls():
    lp = avsim.Loop(STEP, set={"duration_s": 1.0})
    lp.run_until(0.25)
    assert lp.time_s == pytest.approx(0.25)
    assert len(lp.pose) == 3
    assert lp.step()
