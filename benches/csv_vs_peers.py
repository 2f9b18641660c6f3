#!/usr/bin/env python3
"""CSV reading: gfmcheck against the readers users would pick instead, side by side.

Writes one file of 500,000 rows x 10 float columns (time first, then 9 signals), every value
written "%.8e" (~77 MB), then times, best of --repeat runs each on a warm page cache:
  * `gfmcheck inspect FILE` as a whole process (read, parse every column, report; inspect
    reports no hash and computes none, while check and audit hash every file they read:
    SHA-256 at about 1.5 GB/s, some 50 ms of CPU on this file),
  * polars.read_csv with 2 threads and with 1 (if polars is installed),
  * pandas.read_csv, C engine (pandas 3 parses floats round-trip by default) (if pandas is installed),
and prints each time and the ratio gfmcheck / peer (below 1: gfmcheck is faster). The
exactness of gfmcheck's float parsing is tested in tests/trace_csv.rs, not here. Skips (exit 0) when neither pandas nor polars is installed.

Usage: benches/csv_vs_peers.py [--bin target/release/gfmcheck] [--rows N] [--repeat K]
"""
import argparse, os, subprocess, sys, tempfile, time, json

def best(f, k):
    ts = []
    for _ in range(k):
        t = time.perf_counter(); f(); ts.append(time.perf_counter() - t)
    return min(ts)

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default="target/release/gfmcheck")
    ap.add_argument("--rows", type=int, default=500_000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--file", default=None)
    a = ap.parse_args()
    peers = {}
    try:
        import polars as pl
        peers["polars"] = pl
    except ImportError:
        pass
    try:
        import pandas as pd
        peers["pandas"] = pd
    except ImportError:
        pass
    if not peers:
        print("skip: neither polars nor pandas is installed (pip install polars pandas)")
        return 0
    import random
    path = a.file or os.path.join(tempfile.gettempdir(), f"gfmcheck-bench-{a.rows}.csv")
    if not os.path.exists(path):
        rnd = random.Random(1)
        with open(path, "w") as f:
            f.write("time," + ",".join(f"ch{c}" for c in range(1, 10)) + "\n")
            for r in range(a.rows):
                f.write("%.8e," % (r * 2e-5) + ",".join("%.8e" % rnd.uniform(-2, 2) for _ in range(9)) + "\n")
    mb = os.path.getsize(path) / 1e6
    print(f"file: {path}, {mb:.1f} MB, {a.rows} rows x 10 columns")

    def g():
        subprocess.run([a.bin, "inspect", path, "--format", "json"], check=True, stdout=subprocess.DEVNULL)
    g()
    tg = best(g, a.repeat)
    print(f"gfmcheck inspect: {tg:.3f} s ({mb / tg:.0f} MB/s)")
    if "polars" in peers:
        for threads in (2, 1):
            os.environ["POLARS_MAX_THREADS"] = str(threads)
            code = ("import polars as pl, sys, time\n"
                    "pl.read_csv(sys.argv[1])\n"
                    "ts=[]\n"
                    f"for _ in range({a.repeat}):\n"
                    " t=time.perf_counter(); df=pl.read_csv(sys.argv[1]); ts.append(time.perf_counter()-t)\n"
                    "print(min(ts))\n")
            out = subprocess.run([sys.executable, "-c", code, path], check=True,
                                 capture_output=True, text=True, env=dict(os.environ)).stdout.split("\n")
            tp = float(out[0])
            print(f"polars read_csv, {threads} thread(s): {tp:.3f} s ({mb / tp:.0f} MB/s); "
                  f"gfmcheck / polars = {tg / tp:.2f}")
    if "pandas" in peers:
        pd = peers["pandas"]
        pd.read_csv(path, engine="c")
        tp = best(lambda: pd.read_csv(path, engine="c"), a.repeat)
        print(f"pandas read_csv (C engine): {tp:.3f} s ({mb / tp:.0f} MB/s); "
              f"gfmcheck / pandas = {tg / tp:.2f}")
    return 0

if __name__ == "__main__":
    sys.exit(main())
