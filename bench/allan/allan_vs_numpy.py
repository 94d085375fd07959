#!/usr/bin/python3
"""Whole-process speed of `rig allan` against numpy's cumulative-sum overlapping ADEV, side by
side in one run on the same file (docs/performance.md, "Allan deviation").

  /usr/bin/python3 bench/allan/allan_vs_numpy.py [--rig build/bin/rig] [--samples 10000000] [--repeat 5]

Writes N samples of white noise around a 2.4899 bias as raw little-endian f64 to a temporary
file, then times (wall clock, best of --repeat) both whole processes on it at octave taus:
  rig:   `rig allan FILE --rate 100 --json` (reads, computes, prints JSON)
  numpy: a fresh /usr/bin/python3 that np.fromfile()s the file, takes x = cumsum(y - mean),
         and for every m = 2^k <= n/2: sum((x[2m:] - 2 x[m:-m] + x[:-2m])^2) / (2 m^2 (n - 2m + 1)).
It checks that the two curves agree (relative 1e-9) before reporting the ratio.
"""
import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

NUMPY_ADEV = r"""
import sys, json
import numpy as np
y = np.fromfile(sys.argv[1], dtype='<f8')
n = y.size
x = np.concatenate(([0.0], np.cumsum(y - y.mean())))
out = []
m = 1
while m <= n // 2:
    d = x[2 * m:] - 2.0 * x[m:-m] + x[:-2 * m]
    out.append(float(np.sqrt(np.dot(d, d) / (2.0 * m * m * (n - 2 * m + 1)))))
    m *= 2
print(json.dumps(out))
"""


def best_of(cmd, repeat):
    """Best wall-clock and best CPU (user + sys of the child) time over `repeat` runs."""
    best, best_cpu, out = float("inf"), float("inf"), None
    for _ in range(repeat):
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
        best = min(best, time.perf_counter() - t0)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        best_cpu = min(best_cpu, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime))
    return best, best_cpu, out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rig", default=os.path.join(os.path.dirname(__file__), "..", "..", "build", "bin", "rig"))
    ap.add_argument("--samples", type=int, default=10_000_000)
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    rng = np.random.default_rng(1)
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "white.f64")
        (2.4899 + 1e-3 * rng.standard_normal(a.samples)).astype("<f8").tofile(path)
        t_rig, c_rig, out_rig = best_of([a.rig, "allan", path, "--rate", "100", "--json"], a.repeat)
        t_np, c_np, out_np = best_of(["/usr/bin/python3", "-c", NUMPY_ADEV, path], a.repeat)
    rig_adev = json.loads(out_rig)["adev"]
    np_adev = json.loads(out_np)
    if len(rig_adev) != len(np_adev) or any(abs(r - p) > 1e-9 * p for r, p in zip(rig_adev, np_adev)):
        sys.exit(f"curves disagree: rig {rig_adev[:3]}... numpy {np_adev[:3]}...")
    print(f"samples {a.samples}, octave taus {len(rig_adev)}, best of {a.repeat}, whole processes")
    print(f"            wall      cpu (user+sys)")
    print(f"rig allan   {t_rig:.3f} s   {c_rig:.3f} s")
    print(f"numpy ADEV  {t_np:.3f} s   {c_np:.3f} s  (numpy {np.__version__})")
    print(f"ratio       {t_np / t_rig:.2f}x    {c_np / c_rig:.2f}x  (target >= 5x)")


if __name__ == "__main__":
    main()
