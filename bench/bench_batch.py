"""`handeye batch` on an archive of simulated pose sets: 1 job, 2 jobs, a 2-worker Dask LocalCluster.

Run by `make bench` (bench.py); alone: `python bench/bench_batch.py [N_SESSIONS]`. The sessions
are pose sets of 20 poses of the sample eye-in-hand scenario (seeds 0..N-1), written once into a
temporary archive; each run starts `handeye batch` as a user would (start-up included) into a
fresh output folder, and the three runs must write the same summary bytes.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HANDEYE = str(Path(sys.executable).with_name("handeye"))
N_POSES = 20


def make_archive(root: Path, n_sessions: int) -> None:
    """``n_sessions`` pose sets of the sample eye-in-hand scenario with N_POSES poses each."""
    from handeye_cli.io.artefact import make_provenance, read_artefact, write_artefact
    from handeye_cli.stages import simulate as sim_stage

    doc = read_artefact(ROOT / "sample_data" / "eih_arm6_stereo" / "scenario.yaml", "scenario")
    doc["robot"] = {**doc["robot"], "n_poses": N_POSES}
    root.mkdir(parents=True, exist_ok=True)
    for seed in range(n_sessions):
        session = sim_stage.run(doc, source="scenario.yaml", seed=seed)
        prov = make_provenance(["simulate", "scenario.yaml", "--emit", "poseset"], {"seed": seed}, {})
        write_artefact(root / f"session_{seed:04d}.yaml", sim_stage.poseset_doc(session, prov))


def _children_cpu_s() -> float:
    """CPU seconds of every finished child process so far (with their own children: the pool's workers)."""
    import resource

    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _timed(args: list[str]) -> tuple[float, int, float]:
    """Wall time, exit code and CPU time of ``handeye ARGS`` (start-up included)."""
    cpu, start = _children_cpu_s(), time.perf_counter()
    code = subprocess.run([HANDEYE, *args], capture_output=True).returncode
    return time.perf_counter() - start, code, _children_cpu_s() - cpu


def bench_batch(n_sessions: int | None = None) -> None:
    n_sessions = n_sessions or int(os.environ.get("BENCH_BATCH_SESSIONS", "1000"))
    with tempfile.TemporaryDirectory(prefix="handeye-bench-batch-") as tmp:
        tmp_path = Path(tmp)
        start = time.perf_counter()
        make_archive(tmp_path / "sessions", n_sessions)
        made = time.perf_counter() - start
        rows = []
        for label, extra in (("1 job", ["-j", "1"]), ("2 jobs", ["-j", "2"])):
            out = tmp_path / label.replace(" ", "_") / "out"
            out.parent.mkdir()
            wall, code, cpu = _timed(["batch", str(tmp_path / "sessions"), "-o", str(out), "-q", *extra])
            rows.append((label, wall, code, out, cpu))
        from distributed import LocalCluster

        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as lc:
            out = tmp_path / "dask" / "out"
            out.parent.mkdir()
            wall, code, cpu = _timed(
                [
                    "batch",
                    str(tmp_path / "sessions"),
                    "-o",
                    str(out),
                    "-q",
                    "--scheduler",
                    lc.scheduler_address,
                ]
            )
            rows.append(("Dask LocalCluster, 2 workers", wall, code, out, cpu))
        # an unchanged archive: nothing to do
        wall_again, _, cpu_again = _timed(
            ["batch", str(tmp_path / "sessions"), "-o", str(rows[0][3]), "-q", "-j", "1"]
        )
        same = len({(r[3] / "summary.yaml").read_bytes() for r in rows}) == 1
    print(f"## handeye batch: {n_sessions} pose sets of {N_POSES} poses (solve + evaluate each, defaults)\n")
    print(f"archive made in {made:.1f} s; the three runs wrote the same summary bytes: {same}\n")
    # CPU is that of the batch process and its own children: all the work with 1 job; the pool's workers
    # are children of the forkserver and the Dask workers of the cluster's nannies, so not counted there
    print(
        "CPU: of the 1-job run (start-up included); the other runs' workers are not this process's children.\n"
    )
    print("| run | wall time (s) | sessions/s | CPU (s) | CPU per session (s) | exit code |")
    print("|---|---|---|---|---|---|")
    for label, wall, code, _, cpu in rows:
        cpu_text = f"{cpu:.1f} | {cpu / n_sessions:.3f}" if label == "1 job" else "- | -"
        print(f"| {label} | {wall:.1f} | {n_sessions / wall:.2f} | {cpu_text} | {code} |")
    print(f"| re-run, nothing changed (1 job) | {wall_again:.1f} | | {cpu_again:.1f} | | |")
    print()


if __name__ == "__main__":
    bench_batch(int(sys.argv[1]) if len(sys.argv) > 1 else None)
