"""avsim from Python gives what the CLI gives: timeseries.csv bit for bit, runs.jsonl line for
line, the same error messages."""

import csv
import json
import math

import numpy as np
import pytest

import avsim
from conftest import FIXTURES, SCENARIOS

FLAGS = {"measurement_ok", "saturated", "dropped", "found", "in_view"}


def read_csv(path):
    """A CSV of avsim as columns: floats parsed from their shortest round-trip text (an empty
    cell is NaN), flags and frame numbers as ints."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    cols = {}
    for i, name in enumerate(header):
        cells = [r[i] for r in body]
        if name in FLAGS or name == "frame":
            cols[name] = np.array([int(c) for c in cells], dtype=np.int64)
        else:
            cols[name] = np.array([float(c) if c else math.nan for c in cells], dtype=np.float64)
    return header, cols


def assert_same_bits(ours, theirs, name):
    a = np.asarray(ours)
    if a.dtype == bool or np.issubdtype(a.dtype, np.integer):
        assert np.array_equal(a.astype(np.int64), theirs), name
        return
    assert a.dtype == np.float64, name
    assert a.shape == theirs.shape, name
    # bit for bit: compare the IEEE-754 bit patterns (NaN cells both NaN)
    nan = np.isnan(theirs)
    assert np.array_equal(np.isnan(a), nan), f"{name}: NaN cells differ"
    assert np.array_equal(a[~nan].view(np.uint64), theirs[~nan].view(np.uint64)), (
        f"{name}: values differ in their bits"
    )


def test_run_paper_step_equals_cli_timeseries_bit_for_bit(cli, tmp_path):
    out = tmp_path / "cli"
    cli("run", SCENARIOS / "paper_step.toml", "--out", out)
    r = avsim.run(SCENARIOS / "paper_step.toml")
    header, ts = read_csv(out / "timeseries.csv")
    assert list(r.timeseries) == header == list(avsim.TIMESERIES_COLUMNS)
    assert len(ts["t_s"]) == 30001
    for name in header:
        assert_same_bits(r.timeseries[name], ts[name], name)
    header, fr = read_csv(out / "frames.csv")
    assert list(r.frames) == header == list(avsim.FRAMES_COLUMNS)
    for name in header:
        assert_same_bits(r.frames[name], fr[name], name)
    # the summary as summary.json has it
    cli_summary = json.loads((out / "summary.json").read_text())
    assert r.summary == cli_summary


def test_run_save_writes_the_cli_files(cli, tmp_path):
    cli("run", SCENARIOS / "paper_step.toml", "--out", tmp_path / "cli")
    r = avsim.run(SCENARIOS / "paper_step.toml", out=tmp_path / "py")
    for name in ["timeseries.csv", "frames.csv", "summary.json"]:
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name
    for name in ["angles.png", "tracking_error.png", "report.html"]:
        assert (tmp_path / "py" / name).stat().st_size > 0, name
    assert r.summary["frames"] == 751


def bad_scenario(tmp_path):
    text = (SCENARIOS / "paper_step.toml").read_text()
    assert "tc_s = 0.2\nkm = 1.0" in text
    # the tilt axis' integral time made negative: line of [axes.tilt] tc_s
    lines = text.splitlines()
    start = lines.index("[axes.tilt]")
    i = next(k for k in range(start, len(lines)) if lines[k].startswith("tc_s"))
    lines[i] = "tc_s = -0.2"
    path = tmp_path / "bad.toml"
    path.write_text("\n".join(lines) + "\n")
    return path, i + 1


def test_bad_input_raises_with_file_line_key(cli, tmp_path):
    path, line = bad_scenario(tmp_path)
    with pytest.raises(avsim.ScenarioError) as e:
        avsim.load(path)
    err = e.value
    assert isinstance(err, ValueError)
    assert err.file == str(path)
    assert err.line == line
    assert err.key == "axes.tilt.tc_s"
    assert err.override is None
    p = cli("run", path, "--out", tmp_path / "o", check=False)
    assert p.returncode == 2
    assert p.stderr.strip() == f"error: {err}"
    assert str(err).startswith(f"{path}:{line}: `axes.tilt.tc_s`: ")


def test_bad_override_raises_with_key(cli, tmp_path):
    with pytest.raises(avsim.ScenarioError) as e:
        avsim.load(SCENARIOS / "paper_step.toml", set={"axes.pan.kc": "fast"})
    err = e.value
    assert err.key == "axes.pan.kc"
    assert err.override == 'axes.pan.kc="fast"'
    assert err.file is None and err.line is None
    p = cli("run", SCENARIOS / "paper_step.toml", "--set", 'axes.pan.kc="fast"', check=False)
    assert p.returncode == 2
    # the library names the override; the CLI says which flag gave it
    assert str(err).startswith('override axes.pan.kc="fast"'), str(err)
    assert p.stderr.strip() == "error: " + str(err).replace("override ", "--set ", 1)


def test_malformed_toml_names_line_and_column(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text('name = "x"\nduration_s = = 3\n')
    with pytest.raises(avsim.ScenarioError) as e:
        avsim.load(path)
    assert (e.value.file, e.value.line) == (str(path), 2)
    assert e.value.column is not None


def test_batch_from_python_equals_cli_runs_jsonl(cli, tmp_path):
    scenario = FIXTURES / "batch_small.toml"
    cli("batch", scenario, "--runs", 6, "--threads", 1, "--out", tmp_path / "cli", "--no-plots")
    cli_lines = (tmp_path / "cli" / "runs.jsonl").read_text().splitlines()
    b = avsim.batch(scenario, runs=6, threads=2, out=tmp_path / "py")
    assert (tmp_path / "py" / "runs.jsonl").read_text().splitlines() == cli_lines
    assert b.records == [json.loads(line) for line in cli_lines]
    cli_summary = json.loads((tmp_path / "cli" / "summary.json").read_text())
    assert json.loads((tmp_path / "py" / "summary.json").read_text()) == cli_summary
    # columns: numeric ones as numpy arrays
    assert b.runs["run"].tolist() == list(range(6))
    assert b.runs["metrics.rms_error_deg"].dtype == np.float64
    assert b.runs["stable"].dtype == bool
    # a temporary directory gives the same records
    t = avsim.batch(scenario, runs=6, threads=1)
    assert t.out is None and t.records == b.records
