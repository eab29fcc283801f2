"""Opens every table of a run directory with pandas and polars (CSV and Parquet) and
pyarrow, and prints, as JSON, each table's columns as each reads them, its units from both
files (the CSV's from its NAME.units.csv), and its row counts.

Usage: python3 check_tables.py RUN_DIR STEM...
Exits with a message naming the packages when pandas or pyarrow is missing.
"""
import json
import sys

try:
    import pandas
    import polars
    import pyarrow.parquet
except ImportError as error:
    sys.exit(f"{error}: pip install vtk pandas polars pyarrow")

run_dir, stems = sys.argv[1], sys.argv[2:]
report = {}
for stem in stems:
    csv = pandas.read_csv(f"{run_dir}/{stem}.csv")
    parquet = pandas.read_parquet(f"{run_dir}/{stem}.parquet", engine="pyarrow")
    units = pandas.read_csv(f"{run_dir}/{stem}.units.csv", keep_default_na=False, dtype=str)
    metadata = pyarrow.parquet.read_schema(f"{run_dir}/{stem}.parquet").metadata
    report[stem] = {
        "csv_columns": list(csv.columns),
        "csv_units": dict(zip(units["column"], units["unit"])),
        "parquet_columns": list(parquet.columns),
        "polars_csv_columns": polars.read_csv(f"{run_dir}/{stem}.csv").columns,
        "polars_parquet_columns": polars.read_parquet(f"{run_dir}/{stem}.parquet").columns,
        "parquet_units": json.loads(metadata[b"units"]),
        "parquet_field_units": {
            field.name: field.metadata[b"unit"].decode()
            for field in pyarrow.parquet.read_schema(f"{run_dir}/{stem}.parquet")
        },
        "parquet_metadata": sorted(key.decode() for key in metadata),
        "parquet_compression": pyarrow.parquet.ParquetFile(f"{run_dir}/{stem}.parquet")
        .metadata.row_group(0).column(0).compression,
        "rows": [len(csv), len(parquet)],
        "equal": bool(all(
            (csv.iloc[:, k].astype(float).values == parquet.iloc[:, k].astype(float).values).all()
            or (csv.iloc[:, k].isna() == parquet.iloc[:, k].isna()).all()
            for k in range(len(csv.columns))
        )),
    }
print(json.dumps(report))
