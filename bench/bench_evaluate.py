"""`evaluate` against `solve` on the same 30 poses: the must-hold "evaluate with defaults <= 5x solve".

Both stages run in this process on a pose set simulated from the sample
scenario eih_arm6_stereo (two cameras, corners, the scenario's noise), with
their default options, as the CLI would run them less reading and writing
files: `solve` refines on the corners; `evaluate` measures, cross-validates
(``--cv auto``: leave-one-out with linearised refits, at most 10 folds where
they re-solve), draws the error-against-poses curve, renders the Markdown
and draws its one summary plot. The same on the pose pairs alone (no
corners), with `solve`'s default and with ``--refine``.
``python bench/bench_evaluate.py --exact`` also times the exact refits
(every fold re-solved: minutes).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

#: Poses of the benchmark (the must-hold's number).
N_POSES = 30


def _poseset(n: int, seed: int = 0) -> dict:
    from handeye_cli.io.artefact import read_artefact
    from handeye_cli.stages import simulate as sim_stage

    doc = read_artefact(ROOT / "sample_data/eih_arm6_stereo/scenario.yaml", "scenario")
    doc["robot"] = {**doc["robot"], "n_poses": n}
    return sim_stage.poseset_doc(sim_stage.run(doc, source="eih_arm6_stereo", seed=seed), {})


def _pose_pairs(doc: dict) -> dict:
    """The pose set without corners: what a pose-pair table gives."""
    frames = [
        {**f, "observations": [{"camera_id": "cam0", "cam_T_target": f["observations"][0]["cam_T_target"]}]}
        for f in doc["frames"]
    ]
    return {k: v for k, v in doc.items() if k not in ("object_points_m", "cameras")} | {"frames": frames}


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def time_solve_and_evaluate(
    doc: dict, refit: str = "linearised", refine: bool | None = None
) -> tuple[float, float, str]:
    """Wall time (s) of `solve` (defaults, or ``refine``), of `evaluate` with defaults on its calibration,
    and the solver the calibration records."""
    from handeye_cli.io.views import PoseSet
    from handeye_cli.stages import evaluate as ev_stage
    from handeye_cli.stages import evaluate_report
    from handeye_cli.stages import solve as solve_stage
    from handeye_cli.stages.evaluate_plot import summary_png

    options = solve_stage.SolveOptions(refine=refine)
    solved, t_solve = _timed(
        lambda: solve_stage.run(PoseSet.from_doc(doc, "poses"), options=options, provenance={})
    )
    calib = solved.to_dict()
    calib["provenance"] = {"parameters": {} if refine is None else {"refine": refine}}

    def evaluate():
        from handeye_cli.io.views import Calibration, PoseSet

        result = ev_stage.run(
            Calibration.from_doc(calib, "calib"), PoseSet.from_doc(doc, "poses"),
            options=ev_stage.EvaluateOptions(refit=refit), provenance={}, plots=("summary.png",),
        )  # fmt: skip
        evaluate_report.markdown(result.report, {})
        summary_png(result.report)

    _, t_eval = _timed(evaluate)
    return t_solve, t_eval, calib["solver"]


def bench_evaluate(exact: bool = False) -> None:
    """Print solve and evaluate times, defaults, 30 poses (with corners, and pose pairs only)."""
    import matplotlib  # noqa: F401  (imported once here, so that neither timing pays for it)

    doc = _poseset(N_POSES)
    print(f"## evaluate vs solve, {N_POSES} poses (sample scenario eih_arm6_stereo), default options\n")
    print("| input | solve | refits | solve (s) | evaluate (s) | evaluate / solve |")
    print("|---|---|---|---|---|---|")
    pairs = _pose_pairs(doc)
    cases = [("corners, 2 cameras", doc, "linearised", None), ("pose pairs only", pairs, "linearised", None)]
    cases.append(("pose pairs only", pairs, "linearised", True))
    if exact:
        cases.append(("corners, 2 cameras", doc, "exact", None))
    for name, d, refit, refine in cases:
        t_solve, t_eval, solver = time_solve_and_evaluate(d, refit, refine)
        how = f"{solver} ({'default' if refine is None else '--refine'})"
        print(f"| {name} | {how} | {refit} | {t_solve:.2f} | {t_eval:.2f} | {t_eval / t_solve:.1f} |")
    print()


if __name__ == "__main__":
    bench_evaluate(exact="--exact" in sys.argv[1:])
