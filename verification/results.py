"""Machine-readable results: ``reports/metrics.csv`` (long format, design.md).

One row per figure: ``case,model,quantity,section,metric,value,unit``. Rows are upserted
on the key (case, model, quantity, section, metric), so re-running one case replaces its
own rows and leaves every other case's rows alone. Files are written atomically.
"""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import pandas as pd

COLUMNS = ["case", "model", "quantity", "section", "metric", "value", "unit"]
KEY = ["case", "model", "quantity", "section", "metric"]

REPORTS_DIR = Path(os.environ.get("SPHFEM_REPORTS", Path(__file__).resolve().parents[1] / "reports"))


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def metric_row(case, model, metric, value, unit="", quantity="", section=""):
    """One metrics row as a dict (section as text: '1', '2', '3' or '')."""
    return {"case": case, "model": model, "quantity": quantity,
            "section": "" if section in (None, "") else str(section),
            "metric": metric, "value": float(value), "unit": unit}


def write_metrics(rows, path: Path | None = None) -> Path:
    """Upsert ``rows`` (iterable of dicts with COLUMNS) into metrics.csv."""
    path = Path(path) if path is not None else REPORTS_DIR / "metrics.csv"
    new = pd.DataFrame(list(rows), columns=COLUMNS)
    if new.empty:
        return path
    new["section"] = new["section"].fillna("").astype(str)
    if path.exists():
        old = pd.read_csv(path, dtype={"section": str}, keep_default_na=False)
        old = old[COLUMNS]
        merged = pd.concat([old, new], ignore_index=True)
        merged = merged.drop_duplicates(subset=KEY, keep="last")
    else:
        merged = new
    merged = merged.sort_values(KEY, kind="stable").reset_index(drop=True)
    atomic_write_text(path, merged.to_csv(index=False, float_format="%.6g"))
    return path


def read_metrics(path: Path | None = None) -> pd.DataFrame:
    path = Path(path) if path is not None else REPORTS_DIR / "metrics.csv"
    return pd.read_csv(path, dtype={"section": str}, keep_default_na=False)


def write_json(path: Path, obj) -> None:
    atomic_write_text(Path(path), json.dumps(obj, indent=2, sort_keys=True, default=str) + "\n")
