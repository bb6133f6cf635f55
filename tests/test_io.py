"""Result files: roundtrip, atomic writes, refusal of truncated, partial and foreign files."""

from __future__ import annotations

import importlib.util
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import graindrag.io as gio
from graindrag.io import (
    FORMAT_VERSION,
    ResultFileError,
    is_complete,
    list_results,
    read_result,
    write_result,
)

ENGINES = ["netcdf4"] + (["h5netcdf"] if importlib.util.find_spec("h5py") else [])


@pytest.fixture(params=ENGINES)
def engine(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """Run a test once per available xarray engine (h5netcdf needs h5py to write)."""
    monkeypatch.setattr(gio, "ENGINE", request.param)
    return request.param


def partials(directory: Path) -> list[Path]:
    return sorted(directory.glob("*.partial"))


def test_roundtrip_identical(engine: str, synthetic_result: xr.Dataset, tmp_path: Path) -> None:
    ds = synthetic_result
    path = write_result(ds, tmp_path / "run.nc")
    assert path == tmp_path / "run.nc"
    assert partials(tmp_path) == []
    back = read_result(path)
    assert back.attrs["complete"] == 1
    # lossless format: values, dtypes, coords, units and attrs identical (no tolerance)
    xr.testing.assert_identical(back.drop_attrs(deep=False), ds.drop_attrs(deep=False))
    assert {k: v for k, v in back.attrs.items() if k != "complete"} == ds.attrs
    assert back["in_average"].dtype == np.int8
    assert list(back["face"].values) == ["curved", "flat"]
    assert np.isnan(back["field_vx"].values).sum() == np.isnan(ds["field_vx"].values).sum()
    assert is_complete(path)
    assert list_results(tmp_path) == [path]
    # read_result loaded everything: the file can be deleted while the dataset stays usable
    path.unlink()
    assert float(back["drag"].sum()) == pytest.approx(float(ds["drag"].sum()), rel=1e-15)


def test_rewrite_of_a_read_result(
    engine: str, synthetic_result: xr.Dataset, tmp_path: Path
) -> None:
    first = read_result(write_result(synthetic_result, tmp_path / "a.nc"))
    second = read_result(write_result(first, tmp_path / "b.nc"))
    # read -> write -> read is lossless too (encodings of the first file do not interfere)
    xr.testing.assert_identical(second, first)


def test_large_floats_compressed_small_ones_not(
    engine: str, synthetic_result: xr.Dataset, tmp_path: Path
) -> None:
    ds = synthetic_result.assign(big=(("snapshot", "n"), np.zeros((2, 6000)), {"units": "1"}))
    back = read_result(write_result(ds, tmp_path / "run.nc"))
    assert back["big"].encoding.get("zlib") is True  # 12000 float elements > 10k
    assert back["big"].encoding.get("complevel") == 4
    assert not back["drag"].encoding.get("zlib", False)  # 50 elements: left uncompressed


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ResultFileError, match="does not exist"):
        read_result(tmp_path / "nope.nc")
    assert not is_complete(tmp_path / "nope.nc")


def test_result_attrs_are_those_of_the_dataset(
    engine: str, synthetic_result: xr.Dataset, tmp_path: Path
) -> None:
    """The attrs-only read (a sweep's check of every file) gives what read_result gives:
    same keys, values and types (numbers as numpy scalars, text as str)."""
    path = write_result(synthetic_result, tmp_path / "run.nc")
    fast, full = gio.result_attrs(path), dict(read_result(path).attrs)
    assert fast.keys() == full.keys()
    for key, value in full.items():
        assert type(fast[key]) is type(value) and np.array_equal(fast[key], value), key
    partial = tmp_path / "unfinished.nc"
    xr.Dataset(attrs={"complete": 0}).to_netcdf(partial, engine=engine)
    with pytest.raises(ResultFileError, match="not marked complete"):
        gio.result_attrs(partial)
    assert gio.result_attrs(partial, complete=False)["complete"] == 0


@pytest.mark.parametrize("fraction", [0.5, 0.9])
def test_truncated_file_detected(
    engine: str, synthetic_result: xr.Dataset, tmp_path: Path, fraction: float
) -> None:
    path = write_result(synthetic_result, tmp_path / "run.nc")
    size = path.stat().st_size
    with path.open("r+b") as f:
        f.truncate(int(size * fraction))
    with pytest.raises(ResultFileError, match="truncated or corrupt"):
        read_result(path)
    assert not is_complete(path)
    assert list_results(tmp_path) == []


def test_garbage_file_detected(tmp_path: Path) -> None:
    path = tmp_path / "run.nc"
    path.write_bytes(b"not a netCDF file at all\n" * 10)
    with pytest.raises(ResultFileError, match="cannot be opened"):
        read_result(path)
    assert not is_complete(path)


def test_stray_partial_never_counts(
    engine: str, synthetic_result: xr.Dataset, tmp_path: Path
) -> None:
    # a fully written temporary file, as a writer killed just before the rename leaves it
    done = write_result(synthetic_result, tmp_path / "elsewhere" / "run.nc")
    stray = tmp_path / ".run.nc.1234-abcd.partial"
    shutil.copy(done, stray)
    assert not is_complete(stray)
    with pytest.raises(ResultFileError, match="unfinished temporary file"):
        read_result(stray)
    assert list_results(tmp_path, "*") == []
    assert list_results(tmp_path, ".*") == []


def test_not_marked_complete_refused(synthetic_result: xr.Dataset, tmp_path: Path) -> None:
    path = tmp_path / "run.nc"
    synthetic_result.to_netcdf(path, engine=gio.ENGINE)  # written without write_result
    with pytest.raises(ResultFileError, match="not marked complete"):
        read_result(path)
    assert not is_complete(path)


def test_wrong_format_version_refused(synthetic_result: xr.Dataset, tmp_path: Path) -> None:
    ds = synthetic_result.assign_attrs(format_version=FORMAT_VERSION + 1, graindrag_version="9.9")
    path = write_result(ds, tmp_path / "run.nc")
    expected = (
        f"written by graindrag 9.9 with format {FORMAT_VERSION + 1}; "
        f"this graindrag reads format {FORMAT_VERSION}"
    )
    with pytest.raises(ResultFileError, match=expected):
        read_result(path)
    assert not is_complete(path)


def test_versions_filled_in_when_absent(synthetic_result: xr.Dataset, tmp_path: Path) -> None:
    ds = synthetic_result.copy()
    del ds.attrs["format_version"], ds.attrs["graindrag_version"]
    ds.attrs["flag"] = True  # netCDF has no bool: stored as 1
    back = read_result(write_result(ds, tmp_path / "run.nc"))
    assert back.attrs["format_version"] == FORMAT_VERSION
    assert isinstance(back.attrs["graindrag_version"], str)
    assert back.attrs["flag"] == 1


def test_failed_rename_leaves_no_result(
    engine: str, synthetic_result: xr.Dataset, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def killed(src: object, dst: object) -> None:
        raise KeyboardInterrupt("writer killed before the rename")

    monkeypatch.setattr(os, "replace", killed)
    final = tmp_path / "run.nc"
    with pytest.raises(KeyboardInterrupt):
        write_result(synthetic_result, final)
    assert not final.exists()
    assert partials(tmp_path) == []  # the temporary file was cleaned up


def test_failed_write_keeps_previous_result(
    synthetic_result: xr.Dataset, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    final = write_result(synthetic_result, tmp_path / "run.nc")
    before = final.read_bytes()

    def broken(*args: object, **kwargs: object) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", broken)
    with pytest.raises(OSError, match="disk full"):
        write_result(synthetic_result.assign_attrs(drag_mean=-1.0), final)
    assert final.read_bytes() == before
    assert partials(tmp_path) == []
