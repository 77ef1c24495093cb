"""ocp.parallel.sweep: failed cases, process pools, dask and the model each worker is sent."""

import pytest

from dynamics import build_model
from ocp.parallel.sweep import case_row, run_sweep
from ocp.simulate.rk4 import SweepSimulator
from studies.regions import finish_regions
from tests.ocp.parallel._cases import FAST, GRID, read_rows


def test_failed_case_is_a_row_and_the_sweep_goes_on(tmp_path):
    # k_d = 1e9: the deviation mode is far beyond the RK4 step's stability limit
    cases = [(8.0, 1410.0, 33.92, 21.0), (8.0, 1e9, 33.92, 21.0), (14.0, 740.0, 33.92, 21.0)]
    rep = run_sweep(cases, tmp_path / "sweep.csv", FAST, workers=1, progress=False)
    assert rep.complete and rep.n_failed == 1
    rows = {float(r["k_d"]): r for r in read_rows(tmp_path / "sweep.csv")}
    assert rows[1e9]["status"].startswith("failed")
    assert rows[1e9]["L"] == "" and rows[1e9]["region"] == ""
    assert rows[1410.0]["status"] == rows[740.0]["status"] == "ok"
    assert 0 < float(rows[1410.0]["L"]) < 10
    out = finish_regions(tmp_path / "sweep.csv", cases)
    assert out[1]["region"] == "" and out[0]["region"] in (1, 2, 3, 4)
    # a failed row is finished: not recomputed on resume
    again = run_sweep(cases, tmp_path / "sweep.csv", FAST, workers=1, progress=False)
    assert again.n_computed == 0


def test_process_pool_matches_in_process(tmp_path):
    serial = run_sweep(GRID, tmp_path / "a.csv", FAST, workers=1, progress=False)
    pooled = run_sweep(GRID, tmp_path / "b.csv", FAST, workers=2, chunk_size=2, progress=False)
    assert serial.complete and pooled.complete and pooled.workers == 2
    a = {(r["k_r"], r["k_d"]): r for r in read_rows(tmp_path / "a.csv")}
    b = {(r["k_r"], r["k_d"]): r for r in read_rows(tmp_path / "b.csv")}
    assert a == b


def test_run_sweep_refuses_bad_arguments(tmp_path):
    with pytest.raises(ValueError, match="executor"):
        run_sweep(GRID, tmp_path / "s.csv", FAST, executor="mpi")
    with pytest.raises(ValueError, match="scheduler"):
        run_sweep(GRID, tmp_path / "s.csv", FAST, executor="dask")
    with pytest.raises(ValueError, match="k_r, k_d, k_s, C_in"):
        run_sweep([(1.0, 2.0)], tmp_path / "s.csv", FAST)
    with pytest.raises(ValueError, match="k_d"):
        run_sweep([(1.0, -2.0, 3.0, 4.0)], tmp_path / "s.csv", FAST)
    with pytest.raises(ValueError, match="workers"):
        run_sweep(GRID, tmp_path / "s.csv", FAST, workers=0)


# ------------------------------------------------------------------ dask

def test_dask_executor_matches_local(tmp_path):
    distributed = pytest.importorskip("distributed")
    local = run_sweep(GRID, tmp_path / "local.csv", FAST, workers=1, progress=False)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        part = run_sweep(GRID, tmp_path / "dask.csv", FAST, executor="dask", scheduler=client,
                         max_cases=3, chunk_size=1, progress=False)
        rest = run_sweep(GRID, tmp_path / "dask.csv", FAST, executor="dask", scheduler=cluster.scheduler_address,
                         chunk_size=2, progress=False)
    assert local.complete and (part.n_computed, rest.n_resumed, rest.complete) == (3, 3, True)
    a = {(r["k_r"], r["k_d"]): r for r in read_rows(tmp_path / "local.csv")}
    b = read_rows(tmp_path / "dask.csv")
    assert len(b) == len(GRID)
    assert {(r["k_r"], r["k_d"]): r for r in b} == a


# ---------------------------------------------------------------- model spec

def test_pool_workers_compute_the_spec_they_are_sent(tmp_path):
    """Spawned workers rebuild the model from the ModelSpec shipped with every chunk.

    Two one-case chunks on two workers: every row is computed in a spawned process. Each row
    must be the hawkmoth's, as computed here, and not the default fruit fly's.
    """
    from dynamics import ModelSpec
    from ocp.parallel.store import model_record, recorded_model

    spec = ModelSpec.for_insect("hawkmoth")
    cases = [(8.0, 1410.0, 33.92, 21.0), (14.0, 740.0, 33.92, 21.0)]
    rep = run_sweep(cases, tmp_path / "s.csv", FAST, workers=2, chunk_size=1, progress=False, spec=spec)
    assert rep.complete and rep.workers == 2
    rows = {(float(r["k_r"]), float(r["k_d"])): r for r in read_rows(tmp_path / "s.csv")}
    here, default = SweepSimulator(spec.build(), FAST), SweepSimulator(options=FAST)
    for key in cases:
        row, mine, fly = rows[key[:2]], case_row(here, key), case_row(default, key)
        assert row["status"] == mine["status"] == "ok"
        assert float(row["L"]) == pytest.approx(mine["L"], rel=1e-12)
        assert float(row["stroke_amp_deg"]) == pytest.approx(mine["stroke_amp_deg"], rel=1e-12)
        assert fly["status"] != "ok" or abs(fly["L"] - mine["L"]) > 0.05 * abs(mine["L"])
    assert recorded_model(tmp_path / "s.csv") == model_record(spec) and model_record(spec)["insect"] == "hawkmoth"


def test_run_sweep_refuses_two_different_models(tmp_path):
    from dynamics import ModelSpec

    with pytest.raises(ValueError, match="not two different models"):
        run_sweep(GRID, tmp_path / "s.csv", FAST, model=build_model(), spec=ModelSpec.for_insect("robobee"))


def test_batched_rows_equal_case_by_case_rows():
    from ocp.parallel.sweep import case_rows
    sim = SweepSimulator(options=FAST)
    keys = [(8.0, 1410.0, 33.92, 21.0), (8.0, 1e9, 33.92, 21.0), (2.0, 70.0, 33.92, 21.0),
            (14.0, 740.0, 33.92, 21.0), (20.0, 2010.0, 33.92, 21.0)]
    batched = list(case_rows(sim, keys, batch=2))
    single = [case_row(sim, k) for k in keys]
    assert len(batched) == len(keys)
    for a, b in zip(batched, single):
        assert a.keys() == b.keys()
        for c in a:
            assert a[c] == b[c] or (a[c] != a[c] and b[c] != b[c]), (c, a, b)  # NaN == NaN here
    assert sum(r["status"] == "ok" for r in batched) >= 2 and any(r["status"] != "ok" for r in batched)


def test_a_batch_that_raises_is_redone_case_by_case(monkeypatch):
    from ocp.parallel.sweep import case_rows
    sim = SweepSimulator(options=FAST)

    def broken(*a, **k):
        raise RuntimeError("batch call failed")
    monkeypatch.setattr(sim, "run_many", broken)
    keys = [(8.0, 1410.0, 33.92, 21.0), (14.0, 740.0, 33.92, 21.0)]
    assert list(case_rows(sim, keys, batch=2)) == [case_row(sim, k) for k in keys]


def test_an_undriven_case_is_a_finished_failed_row(tmp_path):
    """C_in = 0: PL is undefined, so the row is "failed: ..." (was "ok" with PL blank, which the
    store takes for an unfinished case: every resume computed it again)."""
    import math

    from ocp.parallel.grid import RESULT_COLUMNS

    key = (8.0, 1410.0, 33.92, 0.0)
    row = case_row(SweepSimulator(build_model(), FAST), key)
    assert row["status"] == "failed: PL is not finite (no input power at C_in = 0)"
    assert all(math.isnan(row[c]) for c in RESULT_COLUMNS)
    rep = run_sweep([key], tmp_path / "s.csv", FAST, workers=1, progress=False)
    assert rep.complete and rep.n_failed == 1
    assert run_sweep([key], tmp_path / "s.csv", FAST, workers=1, progress=False).n_computed == 0


def test_result_row_holds_any_simulator_to_finite_numbers():
    import math

    from ocp.parallel.sweep import result_row
    from ocp.simulate.shooting import SimulationResult

    key = (8.0, 1410.0, 33.92, 21.0)
    res = SimulationResult({}, "ok", L=1.2, PL=math.inf, stroke_amp=1.0, rotation_amp=1.0, deviation_min=-0.1,
                           deviation_max=0.1)
    row = result_row(key, res)
    assert row["status"] == "failed: PL is not finite" and math.isnan(row["L"])
    res.PL = 0.2
    assert result_row(key, res)["status"] == "ok" and result_row(key, res)["L"] == 1.2


# ------------------------------------------------------------ row streaming

class _ListQueue(list):
    """The part of a multiprocessing queue a pool worker's _RowSender uses; logs each put."""

    def __init__(self, log):
        super().__init__()
        self.log, self.joined = log, True

    def cancel_join_thread(self):
        self.joined = False

    def put(self, row):
        self.log.append(("sent", row["k_d"]))
        self.append(row)


def test_a_pool_worker_sends_each_row_before_the_next_case_runs(monkeypatch):
    from ocp.parallel import sweep

    log = []
    rows_of = sweep.case_rows

    def logged(sim, keys, batch=sweep.BATCH):
        for row in rows_of(sim, keys, batch=1):
            log.append(("computed", row["k_d"]))
            yield row

    monkeypatch.setattr(sweep, "case_rows", logged)
    sent = _ListQueue(log)
    sender = sweep._RowSender(sent)
    assert not sent.joined  # a worker's exit never waits for unread rows
    keys = [(8.0, 1410.0, 33.92, 21.0), (8.0, 1e9, 33.92, 21.0), (14.0, 740.0, 33.92, 21.0)]
    rows, _ = sender.run_chunk(FAST, keys)
    assert rows == list(sent) and [r["k_d"] for r in rows] == [1410.0, 1e9, 740.0]
    assert log == [(what, k[1]) for k in keys for what in ("computed", "sent")]
    log.clear()
    assert sweep.run_chunk(FAST, keys)[0] == rows and "sent" not in {what for what, _ in log}


@pytest.mark.slow
def test_pool_rows_are_stored_while_their_chunk_is_still_running(tmp_path, monkeypatch):
    """One chunk of three batches on a worker: the first batch's rows reach the store through
    the worker's queue before the chunk's result exists. The transients are 200 wingbeats long so
    that the chunk's later batches outlast the 0.2 s between the parent's looks at the queue."""
    from ocp import ShootingOptions
    from ocp.parallel import sweep
    from ocp.parallel.store import SweepStore
    from ocp.simulate.rk4 import SweepOptions

    options = SweepOptions(shooting=ShootingOptions(n_wingbeats=200, n_average=2, samples_per_wingbeat=100))
    keys = [(k_r, k_d, 33.92, 21.0) for k_r in (8.0, 11.0, 14.0) for k_d in range(700, 1410, 28)][:3 * sweep.BATCH]
    futures, chunk_done = [], []
    drain, append = sweep._drain, SweepStore.append

    def spy_drain(chunks, submit, *args, **kw):
        def recorded(chunk):
            futures.append(submit(chunk))
            return futures[-1]
        return drain(chunks, recorded, *args, **kw)

    def spy_append(self, row):
        new = append(self, row)
        if new:
            chunk_done.append(futures[0].done())
        return new

    monkeypatch.setattr(sweep, "_drain", spy_drain)
    monkeypatch.setattr(SweepStore, "append", spy_append)
    rep = run_sweep(keys, tmp_path / "s.csv", options, workers=2, chunk_size=len(keys), progress=False)
    assert rep.complete and len(futures) == 1 and len(chunk_done) == len(keys) == 75
    assert chunk_done[:sweep.BATCH] == [False] * sweep.BATCH
