"""The time-series formats of cosim.sink: the compact default (npz, float32), the exact ones (npz-exact, csv-exact),
their reader, and the size of an 80 s run's file."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from quadcosim.cosim import scenario as S
from quadcosim.cosim.results import read_csv
from quadcosim.cosim.runner import run
from quadcosim.cosim.sink import (
    FORMATS,
    SINKS,
    Column,
    CsvSink,
    NpzSink,
    TimeseriesFormat,
    npz_lzma_bytes,
    npz_units,
    read_timeseries,
    timeseries_format,
)
from quadcosim.fmus.catalog import ROOT

COLUMNS = [
    Column("plant.roll", "rad", "plant", "roll"),
    Column("plant.p", "rad/s", "plant", "p"),
    Column("controller.theta_hat_x", "", "controller", "theta_hat_x"),
]


def _record(rows: int = 2500, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """A record with awkward values: random floats, a constant column, tiny and large magnitudes."""
    rng = np.random.default_rng(seed)
    t = np.arange(rows) * 1e-3
    data = np.column_stack(
        [0.2 * np.sin(0.5 * t) + 1e-9 * rng.standard_normal(rows), rng.standard_normal(rows) * 1e5, np.full(rows, 0.3)]
    )
    return t, data


def _write(sink, t: np.ndarray, data: np.ndarray, chunk: int = 1000) -> None:
    """Columns once, then the rows chunk by chunk, then commit: as the master and the runner do."""
    sink.set_columns(COLUMNS)
    for k in range(0, len(t), chunk):
        sink.write(t[k : k + chunk], data[k : k + chunk])
    sink.commit()


def test_npz_default_is_one_np_load_with_named_float32_columns_and_exact_time(tmp_path: Path) -> None:
    """The default npz: np.load gives one array per column named like the CSV column, time float64 bit for bit, the
    other columns float32 equal to the values rounded to float32; the units are in the archive's comment."""
    t, data = _record()
    path = tmp_path / "timeseries.npz"
    _write(timeseries_format("npz").sink(tmp_path), t, data)
    z = np.load(path)
    assert z.files == ["time", "plant.roll", "plant.p", "controller.theta_hat_x"]
    assert z["time"].dtype == np.float64 and np.array_equal(z["time"], t)
    for j, c in enumerate(COLUMNS):
        assert z[c.name].dtype == np.float32
        assert np.array_equal(z[c.name], data[:, j].astype(np.float32)), c.name
    assert npz_units(path) == {"time": "s", "plant.roll": "rad", "plant.p": "rad/s", "controller.theta_hat_x": "1"}
    names, units, back = read_timeseries(tmp_path)
    assert names[1:] == [c.name for c in COLUMNS] and units[2] == "rad/s"
    assert back.shape == (len(t), 4) and np.array_equal(back[:, 0], t)


def test_npz_compact_holds_the_npz_values_in_fewer_bytes_every_column_lzma(tmp_path: Path) -> None:
    """npz-compact: np.load gives exactly the npz values; every column is an LZMA member (any zip reader decodes it);
    a smooth noisy column takes at most 3/4 of its npz bytes and the time column (float64 steps) at most 1/3; the same
    record gives the same bytes."""
    rows = 20000
    t = np.arange(rows) * 1e-3
    noisy = 0.2 * np.sin(0.5 * t) + 1e-4 * np.random.default_rng(3).standard_normal(rows)  # what deflate leaves alone
    data = np.column_stack([noisy, np.cumsum(np.full(rows, 1e-3)), np.full(rows, 0.3)])
    for key in ("npz", "npz-compact"):
        (tmp_path / key).mkdir()
        _write(timeseries_format(key).sink(tmp_path / key), t, data)
    plain, compact = (dict(np.load(tmp_path / key / "timeseries.npz")) for key in ("npz", "npz-compact"))
    assert plain.keys() == compact.keys() and all(np.array_equal(plain[k], compact[k]) for k in plain)
    assert all(plain[k].dtype == compact[k].dtype for k in plain)
    with (
        zipfile.ZipFile(tmp_path / "npz" / "timeseries.npz") as a,
        zipfile.ZipFile(tmp_path / "npz-compact" / "timeseries.npz") as b,
    ):
        kinds = {i.filename: (a.getinfo(i.filename).compress_type, i.compress_type) for i in b.infolist()}
        assert kinds["plant.roll.npy"] == (zipfile.ZIP_STORED, zipfile.ZIP_LZMA)
        assert kinds["controller.theta_hat_x.npy"] == (zipfile.ZIP_DEFLATED, zipfile.ZIP_LZMA)
        assert {k[1] for k in kinds.values()} == {zipfile.ZIP_LZMA}
        for name, share in (("plant.roll.npy", 0.75), ("time.npy", 1 / 3)):
            assert b.getinfo(name).compress_size <= share * a.getinfo(name).compress_size, name
    (tmp_path / "again").mkdir()
    _write(timeseries_format("npz-compact").sink(tmp_path / "again"), t, data)
    assert (tmp_path / "again" / "timeseries.npz").read_bytes() == (tmp_path / "npz-compact" / "timeseries.npz").read_bytes()


def test_npz_lzma_bytes_reads_back_as_savez_wrote(tmp_path: Path) -> None:
    """npz_lzma_bytes: np.load gives every array (names, dtypes, shapes, every bit) as from np.savez_compressed, in
    fewer bytes for noisy float64 traces, every member LZMA, the same bytes for the same arrays."""
    rng = np.random.default_rng(5)
    arrays = {
        "t": np.arange(8000) * 1e-2,
        "angle": np.cumsum(rng.standard_normal((8000, 3)), axis=0) * 1e-3,
        "n": np.arange(7, dtype=np.int32),
        "empty": np.zeros((0, 3)),
    }
    packed = npz_lzma_bytes(arrays)
    (tmp_path / "a.npz").write_bytes(packed)
    np.savez_compressed(tmp_path / "b.npz", **arrays)
    with np.load(tmp_path / "a.npz") as z:
        assert z.files == list(arrays)
        for k, v in arrays.items():
            assert z[k].dtype == v.dtype and z[k].shape == v.shape and z[k].tobytes() == v.tobytes(), k
    with zipfile.ZipFile(tmp_path / "a.npz") as z:
        assert {i.compress_type for i in z.infolist()} == {zipfile.ZIP_LZMA} and z.testzip() is None
    assert len(packed) < (tmp_path / "b.npz").stat().st_size
    assert npz_lzma_bytes(arrays) == packed


def test_npz_exact_keeps_every_bit(tmp_path: Path) -> None:
    """npz-exact stores every column as float64: read back, the data equal the written data bit for bit."""
    t, data = _record()
    _write(timeseries_format("npz-exact").sink(tmp_path), t, data)
    _, _, back = read_timeseries(tmp_path / "timeseries.npz")
    assert back[:, 1:].tobytes() == data.tobytes() and back[:, 0].tobytes() == t.tobytes()


def test_csv_exact_is_the_17_digit_csv_bit_for_bit(tmp_path: Path) -> None:
    """csv-exact writes what CsvSink always wrote (np.savetxt with %.17g under the unit header): the same bytes, and
    every value read back exactly."""
    t, data = _record(300)
    sink = timeseries_format("csv-exact").sink(tmp_path)
    assert isinstance(sink, CsvSink)
    _write(sink, t, data, chunk=128)
    text = (tmp_path / "timeseries.csv").read_bytes()
    header = "time [s],plant.roll [rad],plant.p [rad/s],controller.theta_hat_x [1]\n"
    body = "".join(",".join(f"{x:.17g}" for x in row) + "\n" for row in np.column_stack([t, data]))
    assert text == (header + body).encode()
    names, _, back = read_csv(tmp_path / "timeseries.csv")
    assert np.array_equal(back[:, 1:], data)


def test_npz_bytes_depend_on_the_data_only(tmp_path: Path) -> None:
    """The same record written twice (at different times, in different chunks) gives the same bytes."""
    t, data = _record()
    _write(NpzSink(tmp_path / "a" / "timeseries.npz"), t, data, chunk=1000)
    _write(NpzSink(tmp_path / "b" / "timeseries.npz"), t, data, chunk=333)
    assert (tmp_path / "a" / "timeseries.npz").read_bytes() == (tmp_path / "b" / "timeseries.npz").read_bytes()


def test_npz_abort_leaves_nothing_and_the_temporary_exists_while_writing(tmp_path: Path) -> None:
    """From set_columns on a temporary file (and one spill file per column) exists beside the destination; abort
    removes them all and writes no file."""
    t, data = _record(100)
    sink = NpzSink(tmp_path / "timeseries.npz")
    sink.set_columns(COLUMNS)
    sink.write(t, data)
    names = sorted(p.name for p in tmp_path.iterdir())
    assert len(names) == 1 + len(COLUMNS) + 1 and all(n.startswith(".timeseries.npz.") for n in names)
    sink.abort()
    assert list(tmp_path.iterdir()) == []


def test_an_empty_record_is_a_valid_empty_table(tmp_path: Path) -> None:
    """A run that fails before its first row still writes an npz with every column, each of length 0."""
    sink = NpzSink(tmp_path / "timeseries.npz")
    sink.set_columns(COLUMNS)
    sink.commit()
    z = np.load(tmp_path / "timeseries.npz")
    assert len(z.files) == 4 and all(len(z[n]) == 0 for n in z.files)


def test_unknown_format_is_refused_with_the_choices(tmp_path: Path) -> None:
    """An unknown format name gives one message naming the option, the value and every choice."""
    with pytest.raises(ValueError) as err:
        timeseries_format("parquet", "--format")
    msg = str(err.value)
    assert "--format 'parquet'" in msg and all(k in msg for k in FORMATS)


def test_a_format_without_a_sink_is_refused_naming_it_and_the_known_ones(tmp_path: Path) -> None:
    """Every format of FORMATS has its sink; one that has none raises, naming its key and the known ones, and writes
    nothing (no CSV under another suffix)."""
    assert {type(f.sink(tmp_path)) for f in FORMATS.values()} == {NpzSink, CsvSink} and set(FORMATS) == set(SINKS)
    with pytest.raises(ValueError) as err:
        TimeseriesFormat("parquet", "timeseries.parquet", "Apache Parquet").sink(tmp_path)
    msg = str(err.value)
    assert "'parquet'" in msg and all(k in msg for k in SINKS)
    assert list(tmp_path.iterdir()) == []


def test_run_command_rejects_an_unknown_format_with_status_2(tmp_path: Path, capsys) -> None:
    """`quadcosim run --format bogus` stops with status 2 and names the choices, before anything runs."""
    from quadcosim.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["run", str(ROOT / "scenarios" / "paper.toml"), "--out", str(tmp_path / "o"), "--format", "bogus"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "bogus" in err and "npz-exact" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


@pytest.mark.integration
@pytest.mark.slow
def test_an_80_s_run_writes_at_most_20_mb_and_the_values_of_the_record(fmu_dir: Path, tmp_path: Path) -> None:
    """The paper scenario over 80 s in the default format: timeseries.npz of at most 20 MB whose columns are the
    in-memory record rounded to float32 (time exact), and metrics.json names the format and holds the provenance."""
    sc = S.load(ROOT / "scenarios" / "paper.toml", fmu_dir)
    summary = run(sc, tmp_path / "r", plots=False, progress=False)
    path = tmp_path / "r" / "timeseries.npz"
    assert path.stat().st_size <= 20e6
    z = np.load(path)
    res = summary.result
    assert len(z["time"]) == res.rows == 80000
    assert np.array_equal(z["time"], res.time[: res.rows])
    for j, c in enumerate(res.columns):
        assert np.array_equal(z[c.name], res.data[: res.rows, j].astype(np.float32)), c.name
    mets = json.loads((tmp_path / "r" / "metrics.json").read_text())
    assert mets["timeseries"]["format"] == "npz" and mets["timeseries"]["file"] == "timeseries.npz"
    prov = mets["provenance"]
    assert prov["date_utc"].endswith("Z") and set(prov["fmus"]) == set(sc.components)
    for name, comp in sc.components.items():
        with zipfile.ZipFile(comp.fmu) as fmu:
            assert f'guid="{prov["fmus"][name]["guid"]}"' in fmu.read("modelDescription.xml").decode()


def test_npz_keeps_no_rows_in_memory(tmp_path: Path) -> None:
    """The npz sink compresses each column as its rows arrive into a spill file: writing 20 MB of rows (a million) allocates
    under 4 MB at any time (memory stays flat however long the run), and the archive holds every value."""
    import tracemalloc

    t, data = _record(1000)
    sink = NpzSink(tmp_path / "timeseries.npz")
    sink.set_columns(COLUMNS)
    tracemalloc.start()
    try:
        for k in range(1000):
            sink.write(t + k, data)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 4e6, peak
    sink.commit()
    z = np.load(tmp_path / "timeseries.npz")
    assert len(z["time"]) == 1_000_000 and np.array_equal(z["time"][-1000:], t + 999)
    assert np.array_equal(z["plant.p"][:1000], data[:, 1].astype(np.float32))
    assert [p.name for p in tmp_path.iterdir()] == ["timeseries.npz"]
