"""Maps and tolerance studies in chunks, on a real two-worker Dask ``LocalCluster``, and
streamed to Parquet (issue 15 §3): the results are the local run's, to the bit."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from pad_design.cli.main import main
from pad_design.errors import InputError
from pad_design.params import preset
from pad_design.robustness import robustness_study
from pad_design.simulation.drive import tuned_controller
from pad_design.simulation.sweep import pullout_map

P = preset()
LEVER = P.replace(
    load={"lever_mass_kg": 0.03, "lever_length_m": 0.05, "lever_zero_angle_rad": math.pi / 2}
).load
FREE = P.replace(load={"lever_mass_kg": 0.0}).load
CTRL = {}


def controller(vd):
    if vd not in CTRL:
        CTRL[vd] = tuned_controller(P.replace(load=LEVER), 13.0, vd, controller="pi")[0]
    return CTRL[vd]


def _map(**kw):
    return pullout_map(
        P,
        [20.0, 45.0],
        [40.0, 100.0, 150.0],
        [("lever", LEVER), ("free", FREE)],
        ("open", "vector"),
        duration_s=0.25,
        controller=controller,
        **kw,
    )


def _same_maps(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x.point == y.point
        assert x.report.to_dict().keys() == y.report.to_dict().keys()
        for key, value in x.report.to_dict().items():
            other = y.report.to_dict()[key]
            assert value == other or (value != value and other != other), key  # NaN == NaN
        assert np.array_equal(x.theta_rad, y.theta_rad)
        assert np.array_equal(x.delta_alpha_rad, y.delta_alpha_rad)


@pytest.fixture(scope="module")
def local_map():
    return _map()


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as c:
        yield c


def test_the_map_is_the_same_in_chunks(local_map):
    chunked = _map(chunk_size=5)
    _same_maps(local_map, chunked)
    # the map reached both verdicts: some points pull out, some hold
    passed = [m.report.passed for m in local_map]
    assert any(passed) and not all(passed)
    assert any(m.report.teeth_slipped > 0 for m in local_map)


def test_the_map_on_a_two_worker_cluster_is_the_local_map(cluster, local_map):
    from distributed import Client

    with Client(cluster) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        remote = _map(chunk_size=4, scheduler=client)
    _same_maps(local_map, remote)


def test_the_study_on_a_two_worker_cluster_is_the_local_study(cluster):
    kw = {"samples": 6, "scenarios": ("lever_100hz",), "chunk_size": 2, "seed": 3}
    here = robustness_study(P, **kw)
    there = robustness_study(P, scheduler=cluster.scheduler_address, **kw)
    assert np.array_equal(here.sample, there.sample)
    for key in here.margins:
        assert np.array_equal(here.margins[key], there.margins[key]), key
    for key in here.passed:
        assert np.array_equal(here.passed[key], there.passed[key]), key
    # the scenario reached its condition for the motors it judged
    assert here.reached["lever_100hz"].any()


def test_the_map_streams_to_parquet(tmp_path, local_map):
    path = tmp_path / "map.parquet"
    streamed = _map(parquet=str(path), chunk_size=3, keep_traces=False)
    table = pd.read_parquet(path)
    want = pd.DataFrame(local_map.records())
    assert list(table.columns) == list(want.columns)
    pd.testing.assert_frame_equal(table, want, check_dtype=False)
    assert all(m.theta_rad.size == 0 for m in streamed)  # traces not kept


def test_a_failed_map_leaves_the_existing_file_alone(tmp_path):
    path = tmp_path / "map.parquet"
    path.write_text("previous")
    calls = []

    def progress(fraction):
        calls.append(fraction)
        if len(calls) > 3:
            raise RuntimeError("interrupted")

    with pytest.raises(RuntimeError):
        _map(parquet=str(path), chunk_size=3, progress=progress)
    assert path.read_text() == "previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map.parquet"]  # no temporary


def test_bad_scale_options_are_refused_before_any_work(tmp_path, capsys):
    with pytest.raises(InputError, match="chunk size"):
        _map(chunk_size=0)
    code = main(["pullout-map", "--parquet", str(tmp_path / "no" / "m.parquet"), "--quiet"])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert "--parquet" in err and len(err.splitlines()) == 1
    code = main(["pullout-map", "--scheduler", "tcp://127.0.0.1:9", "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "could not connect" in err and len(err.splitlines()) == 1
    assert list(tmp_path.iterdir()) == []
