"""Every class of bad input raises packrelax.InputError (a ValueError) with the message the CLI
prints for the same input, and never crashes the interpreter."""
import math

import pytest

import packrelax
from conftest import SAMPLE, SAMPLE_ARGS, SAMPLE_OPTIONS, cli_error


def raised(call, *args, **kwargs):
    with pytest.raises(packrelax.InputError) as e:
        call(*args, **kwargs)
    assert isinstance(e.value, ValueError)
    return str(e.value)


def test_missing_file(tmp_path):
    path = str(tmp_path / "missing.csv")
    assert raised(packrelax.read_packing, path) == cli_error("info", path)


def test_malformed_line_names_file_and_line(tmp_path):
    path = tmp_path / "bad.txt"
    path.write_text("0 0 0\n1 0 0\n2 zero 0\n0 1 0\n")
    message = raised(packrelax.read_packing, str(path))
    assert message == cli_error("info", path)
    assert f"{path}:3" in message


def test_too_few_spheres(tmp_path):
    path = tmp_path / "one.txt"
    path.write_text("0 0 0\n")
    p = packrelax.read_packing(str(path), diameter=1e-3)
    assert raised(packrelax.relax, p, mode="explicit") == cli_error("relax", path, "--diameter", "1e-3", "-o",
                                                                   tmp_path / "out")


def test_option_refused_by_its_check(sample, tmp_path):
    out = tmp_path / "out"
    assert raised(packrelax.read_packing, SAMPLE, length_unit="furlong") == cli_error(
        "info", SAMPLE, "--length-unit", "furlong")
    assert raised(packrelax.relax, sample, mode="fast") == cli_error("relax", SAMPLE, "--mode", "fast", "-o", out)
    assert raised(packrelax.relax, sample, max_force_ratio=-1) == cli_error(
        "relax", SAMPLE, *SAMPLE_ARGS, "--max-force-ratio", "-1", "-o", out)
    assert raised(packrelax.relax, sample, hybrid_implicit_budget=-1) == cli_error(
        "relax", SAMPLE, *SAMPLE_ARGS, "--hybrid-implicit-budget", "-1", "-o", out)
    assert raised(packrelax.relax, sample, friction_stage="maybe") == cli_error(
        "relax", SAMPLE, *SAMPLE_ARGS, "--friction-stage", "maybe", "-o", out)
    assert raised(packrelax.relax, sample, gravity=[0, 0]) == cli_error(
        "relax", SAMPLE, *SAMPLE_ARGS, "--gravity", "0", "0", "-o", out)


def test_non_finite_numbers(sample, tmp_path):
    out = tmp_path / "out"
    assert raised(packrelax.relax, sample, dt_fraction=math.nan) == cli_error(
        "relax", SAMPLE, *SAMPLE_ARGS, "--dt-fraction", "nan", "-o", out)
    assert raised(packrelax.relax, sample, hybrid_switch_ratio=math.inf) == cli_error(
        "relax", SAMPLE, *SAMPLE_ARGS, "--hybrid-switch-ratio", "inf", "-o", out)
    assert raised(packrelax.relax, sample, hybrid_implicit_budget=math.nan) == cli_error(
        "relax", SAMPLE, *SAMPLE_ARGS, "--hybrid-implicit-budget", "nan", "-o", out)


def test_bad_material(sample, tmp_path):
    assert raised(packrelax.relax, sample, poisson_ratio=0.7) == cli_error(
        "relax", SAMPLE, *SAMPLE_ARGS, "--poisson-ratio", "0.7", "-o", tmp_path / "out")


def test_bad_values_the_library_refuses(sample, tmp_path):
    out = tmp_path / "out"
    assert raised(packrelax.relax, sample, mode="explicit", dt_fraction=2) == cli_error(
        "relax", SAMPLE, *SAMPLE_ARGS, "--dt-fraction", "2", "-o", out)
    assert raised(packrelax.relax, sample, mode="explicit", restitution=0.3) == cli_error(
        "relax", SAMPLE, *SAMPLE_ARGS, "--restitution", "0.3", "-o", out)
    assert raised(packrelax.relax, sample, mode="explicit", resume=str(tmp_path / "nowhere")) == cli_error(
        "relax", SAMPLE, *SAMPLE_ARGS, "--resume", tmp_path / "nowhere", "-o", out)


def test_region_without_mobile_spheres(tmp_path):
    p = packrelax.read_packing(SAMPLE, **SAMPLE_OPTIONS)
    message = raised(packrelax.select, p, shell=40)
    assert message == cli_error("info", SAMPLE, *SAMPLE_ARGS, "--shell", "40")
    assert raised(packrelax.relax, p, shell=40) == cli_error("relax", SAMPLE, *SAMPLE_ARGS, "--shell", "40", "-o",
                                                             tmp_path / "out")


def test_wrong_diameter_is_refused_before_the_run(tmp_path):
    p = packrelax.read_packing(SAMPLE, length_unit="d", diameter=0.5)
    assert raised(packrelax.relax, p, mode="explicit") == cli_error(
        "relax", SAMPLE, "--length-unit", "d", "--diameter", "0.5", "--mode", "explicit", "-o", tmp_path / "out")


def test_run_directory_that_holds_files(sample, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine\n")
    state = packrelax.relax(sample, mode="implicit")
    assert raised(state.write, str(out)) == cli_error("relax", SAMPLE, *SAMPLE_ARGS, "--mode", "implicit", "-o", out)
    state.write(str(out), overwrite=True)
    assert (out / "summary.json").exists() and (out / "notes.txt").exists()


def test_arrays_of_the_wrong_shape():
    with pytest.raises(packrelax.InputError, match="N x 3"):
        packrelax.Packing([[0.0, 0.0], [1.0, 0.0]])
    with pytest.raises(packrelax.InputError, match="not finite"):
        packrelax.Packing([[0.0, 0.0, 0.0], [math.nan, 0.0, 0.0]])
    with pytest.raises(packrelax.InputError, match="coincident"):
        packrelax.Packing([[0.0, 0.0, 0.0], [1e-3, 0.0, 0.0], [1e-3, 0.0, 0.0]])
    with pytest.raises(packrelax.InputError, match="duplicate id"):
        packrelax.Packing([[0.0, 0.0, 0.0], [1e-3, 0.0, 0.0]], ids=[4, 4])
    with pytest.raises(packrelax.InputError, match="radius"):
        packrelax.Packing([[0.0, 0.0, 0.0], [1e-3, 0.0, 0.0]], radii=[5e-4, -1.0])


def test_unknown_keyword_is_a_type_error(sample):
    with pytest.raises(TypeError, match="unexpected keyword argument 'max_stepz'"):
        packrelax.relax(sample, max_stepz=10)
    with pytest.raises(TypeError, match="unexpected keyword argument 'shell'"):
        packrelax.read_packing(SAMPLE, shell=3)
