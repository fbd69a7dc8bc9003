"""100,000 pose pairs through `solve` with defaults: wall time, CPU time and peak memory (issue 12).

Each size runs in its own process so that the peak resident memory is that solve's alone. On a
machine shared with other work, the CPU column is the one to compare (wall time includes waiting).
"""

from __future__ import annotations

import subprocess
import sys

PROBE = """
import resource, sys, time
import numpy as np
from handeye_cli.core import se3
from handeye_cli.core.solve import solve
from handeye_cli.io.views import PoseSet
from handeye_cli.model import Configuration
from handeye_cli.stages.solve import SolveOptions, refine_pose_pairs
n = int(sys.argv[1])
rng = np.random.default_rng(0)
X = se3.make_T(se3.matrix_from_rotvec([0.1, -0.2, 1.5]), [0.04, -0.06, 0.09])
Y = se3.make_T(se3.matrix_from_rotvec([3.1, 0.0, 0.1]), [0.45, -0.14, 0.0])
P = np.tile(np.eye(4), (n, 1, 1))
P[:, :3, :3] = se3.matrix_from_rotvec(rng.normal(0, 0.5, (n, 3)))
P[:, :3, 3] = rng.uniform(-0.5, 0.5, (n, 3))
C = np.linalg.inv(X) @ np.linalg.inv(P) @ Y
arrays = PoseSet(source="bench", raw={}, configuration=Configuration.eye_in_hand, dof=None,
                 indices=list(range(n)), base_T_flange=P, cam_T_target=C)
start, cpu = time.perf_counter(), time.process_time()
result = solve(P, C, "eye_in_hand")
refined = refine_pose_pairs(arrays, result, SolveOptions(), None)  # the default refinement, as `solve` runs it
wall, cpu = time.perf_counter() - start, time.process_time() - cpu
err_mm = 1e3 * float(se3.translation_distance(refined["X"], X))
peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(f"| {n} | {result.diagnostics['pairs']} | {wall:.2f} | {cpu:.2f} | {peak_mb:.0f} | {err_mm:.1e} |")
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


#: Runs one command and prints its wall time, CPU time and peak memory: a process of its own, so that the
#: children's peak (``RUSAGE_CHILDREN`` is the largest of every child waited for) is that command's alone.
TIMED = """
import resource, subprocess, sys, time
start = time.perf_counter()
subprocess.run(sys.argv[1:], check=True)
wall, r = time.perf_counter() - start, resource.getrusage(resource.RUSAGE_CHILDREN)
print(f"{wall:.2f} {r.ru_utime + r.ru_stime:.2f} {r.ru_maxrss / 1024:.0f}")
"""


def bench_cli(n: int) -> None:
    """`handeye solve` on an n-pair CSV table, defaults: wall time, CPU time and peak memory of the child."""
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        table, out = Path(tmp) / "pairs.csv", Path(tmp) / "calib.yaml"
        subprocess.run([sys.executable, "-c", TABLE, str(n), str(table)], check=True)
        cmd = [sys.executable, "-m", "handeye_cli", "solve", str(table), "-o", str(out)]
        timed = [sys.executable, "-c", TIMED, *cmd, "--configuration", "eye_in_hand", "-q"]
        wall, cpu, peak_mb = subprocess.run(timed, check=True, capture_output=True, text=True).stdout.split()
        print(f"| handeye solve, {n} pairs (CSV) | {wall} | {cpu} | {peak_mb} |")


#: One BLAS thread, as the CLI sets it (handeye_cli/cli/app.py): threaded BLAS on these small problems is
#: several times slower, and would time the thread pool rather than the solve.
ONE_THREAD = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def bench_large(sizes=(1_000, 10_000, 100_000), cli_sizes=(20, 100_000)) -> None:
    import os

    print("## solve and its default refinement in process, large noise-free pose sets, one process each\n")
    print("| poses | pairs | wall (s) | CPU (s) | peak memory (MB) | error (mm) |\n|---|---|---|---|---|---|")
    for n in sizes:
        out = subprocess.run(
            [sys.executable, "-c", PROBE, str(n)],
            capture_output=True,
            text=True,
            check=True,
            env={**os.environ, **ONE_THREAD},
        )
        print(out.stdout.strip())
    print()
    print("## the same end to end through the CLI (read, check conventions, solve, refine, write)\n")
    print("| command | wall (s) | CPU (s) | peak memory (MB) |\n|---|---|---|---|")
    for n in cli_sizes:
        bench_cli(n)
    print()


if __name__ == "__main__":
    bench_large()
