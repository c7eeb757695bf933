"""`build.py bench suite --quick` on the smallest scene at a tiny resolution: the CSV has every
column the benchmark promises, a row per run and reference, and finite values (not timings)."""
from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "bench"))
from bench_suite import CSV_COLUMNS  # noqa: E402


def test01_quick_suite_writes_every_column_finite(tmp_path):
    out = tmp_path / "suite"
    run = subprocess.run([sys.executable, str(ROOT / "tests" / "bench" / "bench_suite.py"), "--quick",
                          "--scenes", "light_types", "--resolution", "24", "--no-cache", "--out", str(out)],
                         cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    with open(out / "results.csv") as f:
        reader = csv.DictReader(f)
        assert tuple(reader.fieldnames) == CSV_COLUMNS
        rows = list(reader)
    methods = {r["method"] for r in rows}
    assert {"exhaustive", "lightcuts", "mdlc", "mrcs", "cycles"} <= methods
    assert {r["reference"] for r in rows} == {"exhaustive", "cycles"}
    for r in rows:
        for column in ("threads", "time_s", "shadow_rays", "rel_rmse", "mean_rel_err", "frac_over_2pct", "flip"):
            assert math.isfinite(float(r[column])), f"{column} of {r['method']} {r['setting']}: {r[column]}"
    # Each many-light method against its own exhaustive reference on 3 lights is (near) exact.
    for r in rows:
        if r["reference"] == "exhaustive" and r["method"] in ("lightcuts", "mrcs"):
            assert float(r["rel_rmse"]) < 1e-3, r
    for name in ("error_vs_time_light_types.png", "cut_vs_lights.png", "time_vs_threads.png"):
        assert (out / name).stat().st_size > 1000
