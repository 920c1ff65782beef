"""What the code writes matches what schemas/ says: every name listed in a
schema table exists in the file, and (for the CSVs) the columns are exactly
the listed ones, in order."""
import re
from pathlib import Path

import h5py
import pandas as pd

# `run_dir` (conftest.py): the session's drum run, shared with test_outputs.py.

SCHEMAS = Path(__file__).resolve().parents[2] / "schemas"


def table_names(schema, heading=None):
    """Backticked names in the first column of the schema's tables (under `heading` if given)."""
    text = (SCHEMAS / schema).read_text()
    if heading:
        text = text.split(heading, 1)[1]
        text = text.split("\n# ", 1)[0]
    names = []
    for line in text.splitlines():
        if line.startswith("| `"):
            first = line.split("|")[1]
            names += re.findall(r"`([^`]+)`", first)
    return names


def test_summary_columns_match_schema(run_dir):
    assert list(pd.read_csv(run_dir / "summary.csv").columns) == table_names("summary.md")


def test_events_columns_match_schema(run_dir):
    cols = table_names("events.md", "# `events.csv`")
    assert list(pd.read_csv(run_dir / "events.csv").columns) == cols


def test_checkpoint_has_every_schema_entry(run_dir):
    text = (SCHEMAS / "checkpoint.md").read_text()
    sections = {
        "## Root attributes": ("attr", ""),
        "## `/scenario` attributes": ("attr", "scenario"),
        "## `/particles` datasets": ("data", "particles"),
        "## `/contacts` datasets": ("data", "contacts"),
        "## `/walls` datasets": ("data", "walls"),
        "## `/writers` datasets": ("data", "writers"),
    }
    with h5py.File(run_dir / "checkpoints" / "rot_0001.h5", "r") as f:
        for heading, (kind, group) in sections.items():
            body = text.split(heading, 1)[1].split("\n## ", 1)[0]
            names = []
            for line in body.splitlines():
                if line.startswith("| `"):
                    names += re.findall(r"`([^`]+)`", line.split("|")[1])
            assert names, heading
            g = f[group] if group else f
            for name in names:
                if kind == "attr":
                    assert name in g.attrs, f"{heading}: attribute {name} missing"
                else:
                    assert name in g, f"{heading}: dataset {name} missing"
        assert f.attrs["schema_version"] == 2


def test_trajectory_has_every_schema_entry(run_dir):
    with h5py.File(run_dir / "trajectory.h5", "r") as f:
        for entry in table_names("trajectory.md"):
            path, _, attr = entry.partition("@")
            if "<element>" in path:
                for element in ["position", "velocity", "wet", "granule"]:
                    assert path.replace("<element>", element) in f
            elif attr:
                assert attr in f[path].attrs, entry
            else:
                assert path in f, entry


def test_convergence_table_columns_match_schema():
    # The committed tables of the convergence study (analyze.py's output).
    results = SCHEMAS.parent / "validation" / "convergence" / "results"
    tables = sorted(results.rglob("convergence.csv"))
    assert tables, "no committed convergence.csv"
    for path in tables:
        assert list(pd.read_csv(path).columns) == table_names("convergence.md"), path
