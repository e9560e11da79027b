"""Every example in the README runs as written: its Python blocks, and its shell commands in order, in one
scratch directory.  Not run here: the installs (the suite runs inside one), the test command itself, the
benchmarks (tests/test_benchmarks.py runs each in its short mode) and the commands that need a running Dask
cluster (tests/test_sweep.py starts one and runs the same study through it)."""

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
SKIP = ("pytest", "benchmarks/", "--scheduler-file", "dask scheduler", "dask worker")


def blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)


def commands() -> list[str]:
    out = []
    for block in blocks("sh"):
        for line in block.splitlines():
            line = re.sub(r"\s+#.*$", "", line).strip()
            if not line or line.startswith("#") or any(s in line for s in SKIP):
                continue
            out.append(line.split("&&")[-1].strip())
    return out


def test_the_readme_has_examples():
    assert len(blocks("python")) >= 1 and len(commands()) >= 10


def test_python_examples(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for code in blocks("python"):
        exec(compile(code, "README.md", "exec"), {})


@pytest.mark.slow
def test_shell_examples_in_order(tmp_path):
    for line in commands():
        argv = shlex.split(line)
        if argv[0] == "roadheader":
            argv = [sys.executable, "-m", "roadheader"] + argv[1:]
        elif argv[:3] == ["python3", "-m", "roadheader"]:
            argv = [sys.executable] + argv[1:]
        else:
            pytest.fail(f"README command not understood: {line}")
        done = subprocess.run(argv, cwd=tmp_path, capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, f"{line}\n{done.stderr}"
