"""numpy in and out: a Packing from arrays is the packing the reader makes of the same numbers, the
arrays are read-only views in SI units, and the selection and container fit are the CLI's."""
import json

import numpy as np
import pytest

import packrelax
from conftest import SAMPLE, SAMPLE_ARGS, SAMPLE_OPTIONS, cli


def file_columns():
    data = np.loadtxt(SAMPLE, delimiter=",", skiprows=1)
    return data[:, 0].astype(np.int64), data[:, 1:4], data[:, 4]


def test_read_packing_is_in_metres(sample):
    ids, xyz, r = file_columns()
    d = sample.nominal_diameter
    assert d == pytest.approx(1.59e-3)  # acrylic bead diameter, the file being in units of d
    assert sample.metres_per_unit == d
    np.testing.assert_array_equal(sample.ids, ids)
    np.testing.assert_allclose(sample.centres, xyz * d, rtol=1e-15)
    np.testing.assert_allclose(sample.radii, r * d, rtol=1e-15)
    assert sample.centres.shape == (len(ids), 3) and sample.centres.dtype == np.float64


def test_packing_from_arrays_round_trips(sample):
    ids, xyz, r = file_columns()
    p = packrelax.Packing(xyz, r, ids=ids, **SAMPLE_OPTIONS)
    np.testing.assert_array_equal(p.centres, sample.centres)
    np.testing.assert_array_equal(p.radii, sample.radii)
    np.testing.assert_array_equal(p.ids, sample.ids)
    assert p.nominal_diameter == sample.nominal_diameter
    # Back in: the module's own arrays, in metres, give the same packing.
    q = packrelax.Packing(p.centres, p.radii, ids=p.ids, diameter=p.nominal_diameter)
    np.testing.assert_array_equal(q.centres, p.centres)
    assert q.nominal_diameter == p.nominal_diameter


def test_default_diameter_is_the_clis():
    ids, xyz, r = file_columns()
    p = packrelax.Packing(xyz, length_unit="d")  # no radii: median nearest-neighbour distance
    assert p.diameter_source == "median nearest-neighbour distance"
    info = json.loads(cli("info", SAMPLE, "--length-unit", "d", "--columns", "id,x,y,z,-", "--json").stdout)
    assert p.nominal_diameter == info["nominal_diameter"]["metres"]


def test_diameter_statistic_is_the_clis():
    ids, xyz, r = file_columns()
    for statistic, d in (("median", 2 * np.median(r)), ("mean", 2 * np.mean(r))):
        p = packrelax.Packing(xyz, r, length_unit="d", diameter_statistic=statistic)
        f = packrelax.read_packing(SAMPLE, length_unit="d", diameter_statistic=statistic)
        assert p.diameter_source == f.diameter_source == statistic + " measured diameter"
        # length_unit "d": the file's nominal diameter is the material's 1.59 mm
        assert p.metres_per_unit == pytest.approx(1.59e-3 / d, rel=1e-12)
        assert f.metres_per_unit == pytest.approx(1.59e-3 / d, rel=1e-12)
    with pytest.raises(packrelax.InputError, match="mode"):
        packrelax.Packing(xyz, r, length_unit="d", diameter_statistic="mode")


def test_arrays_are_read_only_views(sample):
    c = sample.centres
    assert not c.flags.writeable and not c.flags.owndata
    with pytest.raises(ValueError):
        c[0, 0] = 1.0
    del sample  # the array keeps its packing alive
    assert np.isfinite(c).all()


def test_select_and_fit_container_are_infos(tmp_path):
    p = packrelax.read_packing(SAMPLE, **SAMPLE_OPTIONS)
    assert not p.selected and not p.fixed.any()
    info = json.loads(cli("info", SAMPLE, *SAMPLE_ARGS, "--shell", 3, "--json").stdout)
    region = packrelax.select(p, shell=3.0)
    assert region["container"] == info["container"]
    del region["container"]
    assert region == info["region"]
    assert p.selected and p.n_mobile == info["region"]["mobile"] == (~p.fixed).sum()
    assert packrelax.fit_container(p) == info["container"]
    assert packrelax.fit_container(p, container="box")["kind"] == "box"


def test_fixed_given_by_the_user_is_used(sample):
    p = packrelax.Packing(sample.centres, sample.radii, diameter=sample.nominal_diameter)
    centre = np.median(p.centres, axis=0)
    fixed = np.linalg.norm(p.centres - centre, axis=1) > 3 * p.nominal_diameter
    p.fixed = fixed
    np.testing.assert_array_equal(p.fixed, fixed)
    state = packrelax.relax(p, mode="implicit")
    np.testing.assert_array_equal(state.fixed, fixed)
    np.testing.assert_array_equal(state.positions[fixed], p.centres[fixed])
    assert state.summary["n_mobile"] == (~fixed).sum()


def test_state_arrays_match_its_csv(sample, tmp_path):
    state = packrelax.relax(sample, mode="implicit")
    state.write(str(tmp_path))
    spheres = np.genfromtxt(tmp_path / "spheres.csv", delimiter=",", names=True)
    contacts = np.genfromtxt(tmp_path / "contacts.csv", delimiter=",", names=True)
    assert len(spheres) == len(state) and len(contacts) == len(state.F_n)
    np.testing.assert_array_equal(spheres["id"], state.ids)
    for k, axis in enumerate("xyz"):
        np.testing.assert_array_equal(spheres[axis], state.positions[:, k])
        np.testing.assert_array_equal(spheres["f" + axis], state.net_force[:, k])
        np.testing.assert_array_equal(contacts["ft" + axis], state.F_t[:, k])
    np.testing.assert_array_equal(contacts["i"], state.pairs[:, 0])
    np.testing.assert_array_equal(contacts["j"], state.pairs[:, 1])
    np.testing.assert_array_equal(contacts["fn"], state.F_n)
    np.testing.assert_array_equal(contacts["sliding"].astype(bool), state.sliding)
