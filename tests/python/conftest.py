"""Shared helpers of the Python module's tests: the shipped sample, the CLI binary, and the
comparison of run directories (summary.json without its wall-clock timings)."""
import json
import os
import subprocess
from pathlib import Path

import pytest

SOURCE_DIR = Path(os.environ.get("PACKRELAX_SOURCE_DIR", Path(__file__).resolve().parents[2]))
BINARY = os.environ.get("PACKRELAX_BINARY", str(SOURCE_DIR / "build" / "src" / "app" / "packrelax"))
SAMPLE = str(SOURCE_DIR / "data" / "voropp_cylinder_tomo.csv")
# How data/README.md and the README read the sample.
SAMPLE_OPTIONS = {"length_unit": "d", "diameter": 1}
SAMPLE_ARGS = ["--length-unit", "d", "--diameter", "1"]

# summary.json keys that hold wall-clock or CPU times: they differ between any two runs.
TIMING_KEYS = {"seconds", "wall_seconds", "mobile_sphere_steps_per_second", "residual_seconds", "timings_s"}


def cli(*args, check=True):
    """Runs the packrelax CLI; returns the CompletedProcess."""
    p = subprocess.run([BINARY, *map(str, args)], capture_output=True, text=True)
    if check and p.returncode != 0:
        raise AssertionError(f"packrelax {' '.join(map(str, args))}: exit {p.returncode}\n{p.stderr}")
    return p


def cli_error(*args):
    """The message the CLI prints for a bad input (exit 2): the text after 'packrelax: error: ', or
    CLI11's message for an option it refuses."""
    p = cli(*args, check=False)
    assert p.returncode == 2, f"exit {p.returncode}: {p.stderr}"
    prefix = "packrelax: error: "
    if prefix in p.stderr:
        return p.stderr[p.stderr.index(prefix) + len(prefix):].rstrip("\n")
    return p.stderr.split("\nRun with --help")[0].strip()


def without_timings(value):
    """A JSON value with the timing keys removed at every depth."""
    if isinstance(value, dict):
        return {k: without_timings(v) for k, v in value.items() if k not in TIMING_KEYS}
    if isinstance(value, list):
        return [without_timings(v) for v in value]
    return value


def compare_directories(a, b, json_files=("summary.json", "analysis.json")):
    """Asserts that directories a and b hold the same files with the same bytes; JSON files are
    compared without their timings."""
    a, b = Path(a), Path(b)
    names_a = sorted(p.name for p in a.iterdir())
    names_b = sorted(p.name for p in b.iterdir())
    assert names_a == names_b
    for name in names_a:
        if name in json_files:
            ja = without_timings(json.loads((a / name).read_text()))
            jb = without_timings(json.loads((b / name).read_text()))
            assert ja == jb, name
        else:
            assert (a / name).read_bytes() == (b / name).read_bytes(), name


@pytest.fixture(scope="session")
def sample():
    import packrelax
    return packrelax.read_packing(SAMPLE, **SAMPLE_OPTIONS)
