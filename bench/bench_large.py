"""100,000 pose pairs through `solve` with defaults: wall time and peak memory (issue: bounded pairs).

Each size runs in its own process so that the peak resident memory is that solve's alone.
"""

from __future__ import annotations

import subprocess
import sys

PROBE = """
import resource, sys, time
import numpy as np
from handeye_cli.core import se3
from handeye_cli.core.solve import solve
n = int(sys.argv[1])
rng = np.random.default_rng(0)
X = se3.make_T(se3.matrix_from_rotvec([0.1, -0.2, 1.5]), [0.04, -0.06, 0.09])
Y = se3.make_T(se3.matrix_from_rotvec([3.1, 0.0, 0.1]), [0.45, -0.14, 0.0])
P = np.tile(np.eye(4), (n, 1, 1))
P[:, :3, :3] = se3.matrix_from_rotvec(rng.normal(0, 0.5, (n, 3)))
P[:, :3, 3] = rng.uniform(-0.5, 0.5, (n, 3))
C = np.linalg.inv(X) @ np.linalg.inv(P) @ Y
start = time.perf_counter()
result = solve(P, C, "eye_in_hand")
wall = time.perf_counter() - start
err_mm = 1e3 * float(se3.translation_distance(result.X, X))
peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(f"| {n} | {result.diagnostics['pairs']} | {wall:.2f} | {peak_mb:.0f} | {err_mm:.1e} |")
"""


def bench_large(sizes=(1_000, 10_000, 100_000)) -> None:
    print("## solve (kronecker, defaults) on large noise-free pose sets, one process each\n")
    print("| poses | pairs | solve time (s) | peak memory (MB) | error (mm) |\n|---|---|---|---|---|")
    for n in sizes:
        out = subprocess.run(
            [sys.executable, "-c", PROBE, str(n)], capture_output=True, text=True, check=True
        )
        print(out.stdout.strip())
    print()


if __name__ == "__main__":
    bench_large()
