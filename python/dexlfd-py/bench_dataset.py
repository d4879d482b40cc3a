"""Episodes/s of `dexlfd.Dataset` beside the CLI's own reader (`dexlfd dataset validate`,
which reads and checks every episode), on the same synthetic Shadow dataset; rounds alternate.

    python bench_dataset.py DEXLFD_BIN [EPISODES] [ROUNDS]
Prints one JSON line per measurement.
"""

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import dexlfd

exe = sys.argv[1]
episodes = int(sys.argv[2]) if len(sys.argv) > 2 else 200
rounds = int(sys.argv[3]) if len(sys.argv) > 3 else 3
with tempfile.TemporaryDirectory() as tmp:
    ds_dir = Path(tmp) / "ds"
    subprocess.run([exe, "dataset", "synth", "--out", ds_dir, "--episodes", str(episodes), "--steps", "99"],
                   check=True, capture_output=True)
    mb = sum(f.stat().st_size for f in ds_dir.rglob("*.mcap")) / 1e6
    for r in range(rounds):
        t = time.perf_counter()
        subprocess.run([exe, "dataset", "validate", ds_dir, "--json"], check=True, capture_output=True)
        cli = time.perf_counter() - t
        t = time.perf_counter()
        ds = dexlfd.Dataset(ds_dir)
        steps = sum(len(ep) for ep in ds)
        py = time.perf_counter() - t
        assert steps == episodes * 99
        for name, secs in (("dexlfd dataset validate", cli), ("dexlfd.Dataset", py)):
            print(json.dumps({"round": r + 1, "reader": name, "episodes": episodes, "mb": round(mb, 1),
                              "secs": round(secs, 3), "episodes_per_s": round(episodes / secs, 1)}))
