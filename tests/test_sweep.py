import os
import signal
import threading
import time
from pathlib import Path

import pytest

from pinbiped import PinbipedError
from pinbiped.cli import main
from pinbiped.sweep import load_results, load_sweep, parse_sweep, run_sweep

SPEC = {
    "name": "passive compass basin",
    "robot": "compass",
    "steps": 4,
    "chunk": 6,
    "axes": {"x0.0": [-0.33, -0.21, 4], "x0.2": [0.8, 1.4, 6]},
}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "res"
    run_sweep(parse_sweep(SPEC), out, workers=1, progress=False)
    return load_results(out).to_pylist()


def test_sweep_records_every_point_and_failures(reference):
    assert len(reference) == 24 and [r["point"] for r in reference] == list(range(24))
    statuses = {r["status"] for r in reference}
    assert "ok" in statuses and statuses - {"ok"}  # some walk, some fall
    for r in reference:
        assert r["walked"] == (r["status"] == "ok")
        if not r["walked"]:
            assert r["reason"]
        else:
            assert 0.5 < r["period"] < 1.0


def test_local_pool_and_dask_localcluster_give_identical_results(tmp_path, reference):
    run_sweep(parse_sweep(SPEC), tmp_path / "pool", workers=2, progress=False)
    assert load_results(tmp_path / "pool").to_pylist() == reference
    run_sweep(parse_sweep(SPEC), tmp_path / "dask", scheduler="local-dask", workers=2, progress=False)
    assert load_results(tmp_path / "dask").to_pylist() == reference


def test_interrupt_and_resume_give_the_same_results(tmp_path, reference, monkeypatch):
    import pinbiped.sweep as sweep

    real = sweep.write_part
    calls = {"n": 0}

    def interrupted(*a, **kw):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(*a, **kw)

    monkeypatch.setattr(sweep, "write_part", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(parse_sweep(SPEC), tmp_path / "r", workers=1, progress=False)
    assert len(list((tmp_path / "r").glob("part-*.parquet"))) == 2
    monkeypatch.setattr(sweep, "write_part", real)
    with pytest.raises(PinbipedError, match="--resume"):
        run_sweep(parse_sweep(SPEC), tmp_path / "r", workers=1, progress=False)
    run_sweep(parse_sweep(SPEC), tmp_path / "r", workers=1, progress=False, resume=True)
    assert load_results(tmp_path / "r").to_pylist() == reference
    other = dict(SPEC, steps=5)
    with pytest.raises(PinbipedError, match="different sweep"):
        run_sweep(parse_sweep(other), tmp_path / "r", workers=1, progress=False, resume=True)


def test_killing_a_dask_worker_loses_nothing(tmp_path, reference):
    from dask.distributed import Client, LocalCluster

    spec = parse_sweep(SPEC)
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None)
    out = tmp_path / "k"
    try:
        client = Client(cluster)
        pids = list(client.run(os.getpid).values())
        client.close()
        done = threading.Event()
        err = []

        def go():
            try:
                run_sweep(spec, out, scheduler=cluster.scheduler_address, progress=False)
            except BaseException as exc:  # noqa: BLE001 - reported below
                err.append(exc)
            done.set()

        th = threading.Thread(target=go)
        th.start()
        deadline = time.time() + 120
        while time.time() < deadline and not list(Path(out).glob("part-*.parquet")):
            time.sleep(0.05)
        os.kill(pids[0], signal.SIGKILL)  # a worker dies mid-sweep
        assert done.wait(300), "the sweep finished"
        th.join()
        assert not err, err
    finally:
        cluster.close()
    assert load_results(out).to_pylist() == reference


def test_sweep_and_plot_cli(tmp_path, capsys):
    import json

    spec = tmp_path / "s.toml"
    spec.write_text(
        'name = "wheel"\nrobot = { kind = "rimless-wheel", N = 8 }\nsteps = 3\nchunk = 4\n'
        '[axes]\n"robot.M" = [0.5, 2.0, 2]\n"slope" = [0.08, 0.12, 3]\n'
    )
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--workers", "1", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["points"] == 6 and doc["walked"] == 6
    assert main(["plot", str(tmp_path / "o")]) == 0
    assert (tmp_path / "o" / "_sweep.png").stat().st_size > 5000
    bad = tmp_path / "b.toml"
    bad.write_text('robot = "compass"\n[axes]\n"speed" = [1, 2, 2]\n')
    assert main(["sweep", str(bad)]) == 2
    assert "axis" in capsys.readouterr().err
    assert load_sweep(spec).digest() == load_sweep(spec).digest()


def test_sweep_analyze_reports_fixed_points(tmp_path):
    spec = parse_sweep({"name": "slopes", "robot": "compass", "steps": 3, "chunk": 2, "analyze": True, "axes": {"slope": [0.04, 0.0525]}})
    run_sweep(spec, tmp_path / "a", workers=1, progress=False)
    rows = load_results(tmp_path / "a").to_pylist()
    assert all(r["walked"] and r["stable"] for r in rows)
    for r in rows:
        import math

        assert abs(r["specific_resistance"] - math.tan(r["p:slope"])) < 1e-5
        assert 0 < r["max_abs_multiplier"] < 1
    # the README's filters for stable points
    pd = pytest.importorskip("pandas")
    dd = pytest.importorskip("dask.dataframe")
    df = pd.read_parquet(tmp_path / "a")
    assert sorted(df[df.stable.eq(True)]["point"]) == [0, 1] == sorted(df[df.walked]["point"])
    got = dd.read_parquet(str(tmp_path / "a"), filters=[("stable", "==", True)]).compute()
    assert sorted(got["point"]) == [0, 1]


def test_bundled_example_specs_parse():
    folder = Path(__file__).parents[1] / "examples" / "sweeps"
    specs = sorted(folder.glob("*.toml"))
    assert len(specs) >= 2
    for p in specs:
        s = load_sweep(p)
        assert s.n_points == len(list(s.points())) > 1
        assert [len(c) for _, c in s.chunks()] == [s.chunk_size(i) for i in range(s.n_chunks)]
