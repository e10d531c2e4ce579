#!/usr/bin/env python3
"""Reads a file that tests/recorder/dataset_writer_test.cpp writes, with h5py and numpy only (no helisim code), and
asserts every column: names, order, dtypes and values. The values are those of range_row() and state_row() there.

    read_with_h5py.py FILE [--expect-rows TABLE=N ...]

By default FILE has both tables with 10000 rows each; --expect-rows lists the tables (and their row counts) instead.
Exit status 0 when everything matches.
"""
import argparse
import sys

import h5py
import numpy as np


def expected_ranges(n):
    i = np.arange(n, dtype=np.uint64)
    fi = i.astype(np.float64)
    return {
        "t": fi * 0.01,
        "seq": np.uint64(0xFFFFFFFF00000000) + i,
        "range": fi[:, None] + np.arange(8, dtype=np.float64)[None, :] * 0.125,
        "valid": ((i * 7) % 256).astype(np.uint8),
        "status": (7 - 3 * i.astype(np.int64)).astype(np.int32),
    }


def expected_state(n):
    i = np.arange(n, dtype=np.int64)
    fi = i.astype(np.float64)
    return {
        "t": fi * 0.01,
        "q": (i % 97).astype(np.float64)[:, None] * 0.5 - np.arange(4, dtype=np.float64)[None, :] * 0.25,
        "frame": (i - 5000) * 1000000007,
        "flags": (np.uint32(0xF0000000) | i.astype(np.uint32)).astype(np.uint32),
        "stamp_ns": np.uint64(1700000000000000000) + i.astype(np.uint64) * np.uint64(10000000),
        "mode": (i % 5).astype(np.uint8),
    }


# name -> (column dtypes in file order, expected values)
TABLES = {
    "ranges": ([("t", "<f8", ()), ("seq", "<u8", ()), ("range", "<f8", (8,)), ("valid", "u1", ()),
                ("status", "<i4", ())], expected_ranges),
    "state": ([("t", "<f8", ()), ("q", "<f8", (4,)), ("frame", "<i8", ()), ("flags", "<u4", ()),
               ("stamp_ns", "<u8", ()), ("mode", "u1", ())], expected_state),
}

METADATA_TEXT = {
    "parameters": 'base = "r50"\nWT = 122.85  # lb\n',
    "scenario": "hover, 8-channel ranging \u00b0",
    "software_version": "helisim 0.1.0",
    "empty": "",
}
METADATA_NUMBERS = {"seed": 42.0, "rate_hz": 100.0, "pi": 3.141592653589793}


def check(condition, message, failures):
    if not condition:
        failures.append(message)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file")
    parser.add_argument("--expect-rows", action="append", default=[], metavar="TABLE=N")
    args = parser.parse_args()
    expect = {name: 10000 for name in TABLES}
    if args.expect_rows:
        expect = {}
        for item in args.expect_rows:
            name, rows = item.split("=")
            expect[name] = int(rows)

    failures = []
    with h5py.File(args.file, "r") as f:
        check(sorted(f.keys()) == sorted(expect), f"tables {sorted(f.keys())}, expected {sorted(expect)}", failures)
        for name, rows in expect.items():
            if name not in f:
                continue
            columns, expected = TABLES[name]
            dataset = f[name]
            check(isinstance(dataset, h5py.Dataset) and dataset.ndim == 1, f"{name}: not a 1-D dataset", failures)
            check(dataset.maxshape == (None,), f"{name}: maxshape {dataset.maxshape}, not unlimited", failures)
            check(dataset.shape == (rows,), f"{name}: shape {dataset.shape}, expected ({rows},)", failures)
            names = list(dataset.dtype.names or ())
            check(names == [c[0] for c in columns], f"{name}: columns {names}", failures)
            for column, dtype, shape in columns:
                if column not in names:
                    continue
                got = dataset.dtype.fields[column][0]
                check(got.base == np.dtype(dtype) and got.shape == shape,
                      f"{name}.{column}: dtype {got.base.str}{got.shape}, expected {dtype}{shape}", failures)
            data = dataset[:]
            for column, values in expected(rows).items():
                if column not in names:
                    continue
                got = data[column]
                if got.shape != values.shape:
                    failures.append(f"{name}.{column}: shape {got.shape}, expected {values.shape}")
                elif not np.array_equal(got, values):
                    bad = np.nonzero(np.any((got != values).reshape(rows, -1), axis=1))[0]
                    failures.append(f"{name}.{column}: {len(bad)} rows differ, first {bad[:5]}")
            # Column access, as a user would do it.
            check(np.array_equal(dataset["t"], np.arange(rows) * 0.01), f"{name}['t'] by column", failures)

        for key, value in METADATA_TEXT.items():
            got = f.attrs.get(key)
            check(isinstance(got, str) and got == value, f"attribute {key}: {got!r}, expected {value!r}", failures)
        big = f.attrs.get("big_text")
        check(isinstance(big, str) and len(big) >= 100000 and big.startswith("KEY_0 = 0.000000\n"),
              f"attribute big_text: {type(big)} {len(big) if big is not None else 0}", failures)
        for key, value in METADATA_NUMBERS.items():
            got = f.attrs.get(key)
            check(got is not None and float(got) == value, f"attribute {key}: {got!r}, expected {value!r}", failures)

    for failure in failures:
        print(f"read_with_h5py: {args.file}: {failure}", file=sys.stderr)
    if not failures:
        print(f"read_with_h5py: {args.file}: OK ({', '.join(f'{n} {r} rows' for n, r in expect.items())})")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
