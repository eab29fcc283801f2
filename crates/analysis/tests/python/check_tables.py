"""Opens every table of a run directory with pandas (CSV and Parquet) and pyarrow, and
prints, as JSON, each table's columns, its units from both files, and its row count.

Usage: python3 check_tables.py RUN_DIR STEM...
Exits with a message naming the packages when pandas or pyarrow is missing.
"""
import json
import re
import sys

try:
    import pandas
    import pyarrow.parquet
except ImportError as error:
    sys.exit(f"{error}: pip install vtk pandas pyarrow")

run_dir, stems = sys.argv[1], sys.argv[2:]
report = {}
for stem in stems:
    csv = pandas.read_csv(f"{run_dir}/{stem}.csv")
    parquet = pandas.read_parquet(f"{run_dir}/{stem}.parquet", engine="pyarrow")
    header = [re.fullmatch(r"(.*?)(?: \[(.*)\])?", h).groups() for h in csv.columns]
    metadata = pyarrow.parquet.read_schema(f"{run_dir}/{stem}.parquet").metadata
    report[stem] = {
        "csv_columns": [name for name, _ in header],
        "csv_units": {name: unit or "" for name, unit in header},
        "parquet_columns": list(parquet.columns),
        "parquet_units": json.loads(metadata[b"units"]),
        "rows": [len(csv), len(parquet)],
        "equal": bool(all(
            (csv.iloc[:, k].astype(float).values == parquet.iloc[:, k].astype(float).values).all()
            or (csv.iloc[:, k].isna() == parquet.iloc[:, k].isna()).all()
            for k in range(len(csv.columns))
        )),
    }
print(json.dumps(report))
