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


#: Writes the same chain as a CSV pose-pair table (docs/pose-pairs.md) for `handeye solve` end to end.
TABLE = """
import sys
import numpy as np
from handeye_cli.core import se3
from handeye_cli.io.posepairs import CSV_QUAT_COLUMNS
n, path = int(sys.argv[1]), sys.argv[2]
rng = np.random.default_rng(0)
X = se3.make_T(se3.matrix_from_rotvec([0.1, -0.2, 1.5]), [0.04, -0.06, 0.09])
Y = se3.make_T(se3.matrix_from_rotvec([3.1, 0.0, 0.1]), [0.45, -0.14, 0.0])
P = se3.make_T(se3.matrix_from_rotvec(rng.normal(0, 0.5, (n, 3))), rng.uniform(-0.5, 0.5, (n, 3)))
C = se3.invert_T(X) @ se3.invert_T(P) @ Y
rows = np.column_stack([0.1 * np.arange(n), P[:, :3, 3], se3.quat_xyzw_from_matrix(P[:, :3, :3]),
                        C[:, :3, 3], se3.quat_xyzw_from_matrix(C[:, :3, :3])])
np.savetxt(path, rows, delimiter=",", fmt="%.17g", header=",".join(CSV_QUAT_COLUMNS), comments="")
"""


def bench_cli(n: int) -> None:
    """`handeye solve` on an n-pair CSV table, defaults: wall time, CPU time and peak memory of the child."""
    import resource
    import tempfile
    import time
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        table, out = Path(tmp) / "pairs.csv", Path(tmp) / "calib.yaml"
        subprocess.run([sys.executable, "-c", TABLE, str(n), str(table)], check=True)
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        cmd = [sys.executable, "-m", "handeye_cli", "solve", str(table), "-o", str(out)]
        subprocess.run([*cmd, "--configuration", "eye_in_hand", "-q"], check=True)
        wall = time.perf_counter() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
        print(f"| handeye solve, {n} pairs (CSV) | {wall:.1f} | {cpu:.1f} | {after.ru_maxrss / 1024:.0f} |")


def bench_large(sizes=(1_000, 10_000, 100_000), cli_sizes=(100_000,)) -> None:
    print("## solve (kronecker, defaults) on large noise-free pose sets, one process each\n")
    print("| poses | pairs | solve time (s) | peak memory (MB) | error (mm) |\n|---|---|---|---|---|")
    for n in sizes:
        out = subprocess.run(
            [sys.executable, "-c", PROBE, str(n)], capture_output=True, text=True, check=True
        )
        print(out.stdout.strip())
    print()
    print("## the same end to end through the CLI (read, check conventions, solve, refine, write)\n")
    print("| command | wall (s) | CPU (s) | peak memory of a child (MB) |\n|---|---|---|---|")
    for n in cli_sizes:
        bench_cli(n)
    print()


if __name__ == "__main__":
    bench_large()
