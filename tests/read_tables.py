"""Read every table of a gesture build folder with pyarrow, DuckDB and polars,
and every Parquet file inside its artifacts (the evaluation's metrics, the
training logs).

Prints JSON: {"<stage>/<table>" or "<stage>/<artifact>/<file>.parquet":
{"pyarrow": rows, "duckdb": rows|null, "polars": rows|null}, "doc": ...}.
Used by tests/e2e.rs to check the tables are plain, readable Parquet.
"""
import glob
import json
import os
import sys

import pyarrow.dataset as ds

try:
    import duckdb
except ImportError:
    duckdb = None
try:
    import polars as pl
except ImportError:
    pl = None

build = sys.argv[1]
out = {}
tables = sorted(
    os.path.dirname(m) for m in glob.glob(os.path.join(build, "*", "*", "_manifest.json"))
) + sorted(glob.glob(os.path.join(build, "*", "_failures")))
in_artifacts = [
    f
    for f in sorted(glob.glob(os.path.join(build, "*", "*", "**", "*.parquet"), recursive=True))
    if not any(f.startswith(t + os.sep) for t in tables)
]
for d in tables + in_artifacts:
    key = os.path.relpath(d, build)
    pattern = d if d.endswith(".parquet") else os.path.join(d, "*.parquet")
    table = ds.dataset(d, format="parquet").to_table()
    entry = {"pyarrow": table.num_rows, "duckdb": None, "polars": None}
    if duckdb is not None:
        con = duckdb.connect()
        entry["duckdb"] = con.execute(f"SELECT count(*) FROM read_parquet('{pattern}')").fetchall()[0][0]
        # Nested columns must come through too.
        con.execute(f"SELECT * FROM read_parquet('{pattern}') LIMIT 3").fetchall()
    if pl is not None:
        entry["polars"] = pl.read_parquet(pattern).height
    out[key] = entry
    if key == "segment/sentences":
        out["doc"] = table.schema.field("start_s").metadata[b"gesture.doc"].decode()
print(json.dumps(out))
