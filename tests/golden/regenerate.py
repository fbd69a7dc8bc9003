"""`make demo-golden`: run the demo pipeline and keep its text outputs as tests/golden/demo/.

Run it only when a change of behaviour is meant (a new default, a fixed bug), then read the diff
of tests/golden/demo/ before committing it: tests/cli/test_demo_outputs.py holds every later
change of code to these outputs.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = ROOT / "tests" / "golden" / "demo"
#: Outputs compared by value; plots (PNG) are checked for being there and decodable only, since their
#: anti-aliased pixels follow the float rounding of each CPU.
TEXT_SUFFIXES = (".yaml", ".md", ".py")


def run_demo(out: Path, handeye: str | None = None) -> None:
    """scripts/demo.sh into OUT, from the repository root (the commands recorded are relative)."""
    exe = handeye or str(Path(sys.executable).with_name("handeye"))
    env = {"HANDEYE": exe, "PATH": "/usr/bin:/bin", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    subprocess.run(["bash", "scripts/demo.sh", str(out)], cwd=ROOT, env=env, check=True, capture_output=True)


def text_outputs(out: Path) -> dict[str, bytes]:
    return {
        p.relative_to(out).as_posix(): p.read_bytes()
        for p in sorted(out.rglob("*"))
        if p.is_file() and p.suffix in TEXT_SUFFIXES
    }


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        run_demo(out)
        files = text_outputs(out)
        shutil.rmtree(GOLDEN, ignore_errors=True)
        for name, data in files.items():
            (GOLDEN / name).parent.mkdir(parents=True, exist_ok=True)
            (GOLDEN / name).write_bytes(data)
    print(
        f"wrote {len(files)} files to {GOLDEN.relative_to(ROOT)}; read `git diff {GOLDEN.relative_to(ROOT)}`"
    )


if __name__ == "__main__":
    main()
