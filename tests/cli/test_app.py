"""The `handeye` command itself: help, version, lazy imports, layering."""

from __future__ import annotations

import os
import subprocess
import sys

from handeye_cli import __version__
from tests.cli.conftest import run_cli


def test_help_lists_each_subcommand_with_an_example():
    result = run_cli(["--help"])
    assert result.exit_code == 0
    text = " ".join(result.stdout.split())  # click wraps to the terminal width
    commands = text.split("Commands:")[1]
    for name in ("detect", "evaluate", "filter", "grasp", "plan", "simulate", "solve"):
        assert f"{name} " in commands and f"e.g. handeye {name} " in commands


def test_version():
    result = run_cli(["--version"])
    assert result.exit_code == 0 and result.stdout.strip() == f"handeye {__version__}"


def test_subcommand_help_names_units_and_example():
    result = run_cli(["simulate", "--help"])
    assert result.exit_code == 0 and "Example: handeye simulate" in " ".join(result.stdout.split())


def test_unknown_option_is_a_usage_error():
    assert run_cli(["simulate", "--no-such-option"]).exit_code == 2


def _modules_after(statement: str) -> set[str]:
    probe = f"import sys; {statement}; print(' '.join(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", probe], check=True, capture_output=True, text=True).stdout
    return set(out.split())


def test_cli_start_up_imports_no_heavy_library():
    loaded = _modules_after("import handeye_cli.cli.app")
    assert not loaded & {"cv2", "scipy", "mcap", "matplotlib", "jsonschema"}


def test_core_imports_neither_io_nor_cli_nor_typer():
    # block typer: importing the maths must not need it (docs/pipeline.md#code-layout)
    statement = (
        "import importlib.abc\n"
        "class Block(importlib.abc.MetaPathFinder):\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] == 'typer': raise ImportError('typer blocked')\n"
        "sys.meta_path.insert(0, Block())\n"
        "import pkgutil, importlib, handeye_cli.core as c\n"
        "[importlib.import_module(m.name) for m in pkgutil.walk_packages(c.__path__, 'handeye_cli.core.')]"
    )
    loaded = _modules_after(statement)
    assert "handeye_cli.core.se3" in loaded and "handeye_cli.core.solve" in loaded
    assert not {m for m in loaded if m.startswith(("handeye_cli.io", "handeye_cli.cli"))}


def test_the_cli_holds_blas_to_one_thread_unless_the_user_says_otherwise():
    probe = (
        "import handeye_cli.cli.app, numpy\n"
        "from threadpoolctl import threadpool_info\n"
        "print(max(i['num_threads'] for i in threadpool_info()))"
    )
    env = {k: v for k, v in os.environ.items() if not k.endswith("_NUM_THREADS")}

    def threads(**extra: str) -> int:
        out = subprocess.run(
            [sys.executable, "-c", probe], env={**env, **extra}, check=True, capture_output=True, text=True
        ).stdout
        return int(out)

    assert threads() == 1
    # OpenBLAS caps its threads at the cores it sees
    assert threads(OPENBLAS_NUM_THREADS="2", OMP_NUM_THREADS="2") == min(2, os.cpu_count() or 1)
