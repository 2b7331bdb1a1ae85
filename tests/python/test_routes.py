"""The module relaxes the shipped sample by each route and gets the CLI's numbers: the run
directory state.write writes is the CLI's, byte for byte (summary.json without its timings), and
the analysis is the CLI's."""
import csv
import json

import numpy as np
import pytest

import packrelax
from conftest import SAMPLE, SAMPLE_ARGS, cli, compare_directories, without_timings

MODES = ["explicit", "implicit", "hybrid"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory, sample):
    """Per mode: the CLI's run directory (cli), the module's with out= (py), and the state."""
    out = {}
    for mode in MODES:
        base = tmp_path_factory.mktemp(mode)
        cli("relax", SAMPLE, *SAMPLE_ARGS, "--mode", mode, "-o", base / "cli")
        state = packrelax.relax(sample, mode=mode, out=str(base / "py"))
        out[mode] = (base, state)
    return out


@pytest.mark.parametrize("mode", MODES)
def test_run_directory_is_the_clis(runs, mode):
    base, state = runs[mode]
    assert state.status == "converged", state.message
    assert state.route == mode and state.summary["status"] == "converged"
    compare_directories(base / "cli", base / "py")


@pytest.mark.parametrize("mode", MODES)
def test_state_write_writes_the_run_directory(runs, mode, tmp_path):
    base, state = runs[mode]
    state.write(str(tmp_path / "written"))
    # checkpoint.bin: the explicit driver writes it while it runs (into out=), state.write does not.
    (tmp_path / "py").mkdir()
    for f in (base / "py").iterdir():
        if f.name != "checkpoint.bin":
            (tmp_path / "py" / f.name).write_bytes(f.read_bytes())
    compare_directories(tmp_path / "py", tmp_path / "written", json_files=())


def test_without_out_no_checkpoint_is_written_or_counted(runs, sample, tmp_path):
    base, _ = runs["explicit"]
    state = packrelax.relax(sample, mode="explicit")
    state.write(str(tmp_path / "py"))
    assert not (tmp_path / "py" / "checkpoint.bin").exists()
    cli_summary = json.loads((base / "cli" / "summary.json").read_text())
    assert cli_summary["events"]["checkpoints"] == 1 and state.summary["events"]["checkpoints"] == 0
    cli_summary["events"]["checkpoints"] = 0
    assert without_timings(state.summary) == without_timings(cli_summary)
    for f in (base / "cli").iterdir():
        if f.name not in ("summary.json", "checkpoint.bin"):
            assert f.read_bytes() == (tmp_path / "py" / f.name).read_bytes(), f.name


@pytest.mark.parametrize("mode", MODES)
def test_arrays_are_the_states(runs, mode):
    base, state = runs[mode]
    n, m = len(state), state.summary["n_contacts"]
    assert m > 0 and state.pairs.shape == (m, 2) and state.F_n.shape == (m,)
    assert state.F_t.shape == (m, 3) and state.normal.shape == (m, 3)
    assert state.positions.shape == (n, 3) and state.net_force.shape == (n, 3)
    assert state.net_torque.shape == (n, 3) and state.fixed.dtype == bool
    assert (~state.fixed).sum() == state.summary["n_mobile"]
    assert np.all(state.pairs[:, 0] < state.pairs[:, 1])
    assert np.all(state.F_n >= 0)
    assert np.all((state.mobilisation >= 0) & (state.mobilisation <= 1 + 1e-12))
    mu = state.summary["material"]["friction"]
    ft = np.linalg.norm(state.F_t, axis=1)
    # The flag is the slipping threshold of model/slip_threshold.hpp (mobilisation within 1e-6 of 1).
    np.testing.assert_array_equal(state.sliding, state.mobilisation >= 1 - 1e-6)
    # The explicit and implicit states of this sample have contacts at the threshold; the hybrid's,
    # polished by its history stage, has none (largest mobilisation 0.99991).
    assert state.sliding.sum() > 0 or mode == "hybrid"
    np.testing.assert_allclose(ft[state.sliding], mu * state.F_n[state.sliding], rtol=1e-5)
    # F_t lies in the tangent plane.
    assert np.max(np.abs(np.einsum("ij,ij->i", state.F_t, state.normal))) <= 1e-9 * np.max(state.F_n)
    traces = state.traces
    assert traces and all(isinstance(v, np.ndarray) and len(v) > 0 for v in traces.values())


@pytest.mark.parametrize("mode", ["explicit", "hybrid"])
def test_analysis_is_the_clis(runs, mode, tmp_path):
    base, state = runs[mode]
    cli("analyze", base / "cli", "-o", tmp_path / "cli")
    result = packrelax.analyze(state, out=str(tmp_path / "py"))
    compare_directories(tmp_path / "cli", tmp_path / "py")
    for key in ("n", "phi", "z_c", "q", "z_iso", "l_star"):
        assert key in result
    assert result["has_forces"] and result["n"] == state.summary["n_mobile"]
    gr = result["curves"]["gr"]
    assert all(isinstance(v, np.ndarray) for v in gr.values())
    with open(tmp_path / "cli" / "gr.csv") as f:
        header = next(csv.reader(f))
    assert list(gr) == header


def test_analysis_of_a_packing_is_the_clis_of_the_file(tmp_path, sample):
    cli("analyze", SAMPLE, *SAMPLE_ARGS, "-o", tmp_path / "cli")
    result = packrelax.analyze(sample, out=str(tmp_path / "py"))
    compare_directories(tmp_path / "cli", tmp_path / "py")
    assert not result["has_forces"] and result["q"] is None


def test_threads_give_the_clis_numbers_for_the_same_count(tmp_path, sample):
    cli("relax", SAMPLE, *SAMPLE_ARGS, "--mode", "explicit", "--threads", 2, "-o", tmp_path / "cli")
    packrelax.relax(sample, mode="explicit", threads=2, out=str(tmp_path / "py"))
    compare_directories(tmp_path / "cli", tmp_path / "py")


def test_compare_is_the_clis(runs, tmp_path):
    (base_e, state_e), (base_h, state_h) = runs["explicit"], runs["hybrid"]
    out = tmp_path / "compare.json"
    cli("compare", base_e / "cli", base_h / "cli", "-o", out)
    with open(out) as f:
        expected = json.load(f)
    result = packrelax.compare(state_e, state_h)
    for key in ("contacts", "bearing", "threshold", "displacement_d", "same_input", "normal_force"):
        assert result[key] == pytest.approx(expected[key], rel=1e-12), key
    assert result["contacts"]["common"] > 0.9 * result["contacts"]["a"]
    assert packrelax.compare(state_h, state_h)["contacts"]["common_over_union"] == 1.0
    with pytest.raises(packrelax.InputError, match="q epsilon"):
        packrelax.compare(state_e, state_h, q_epsilon=2.0)
