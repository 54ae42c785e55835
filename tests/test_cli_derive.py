"""``pad-design derive`` and the fast-path import rules."""

import subprocess
import sys

from pad_design.cli.main import main
from pad_design.symbolic.report import render


def test_derive_prints_each_format(capsys):
    for fmt in ("text", "latex", "markdown"):
        assert main(["derive", "--format", fmt]) == 0
        out = capsys.readouterr().out
        assert out == render(fmt)
    assert "misprint (follows θ = kα)" in out


def test_derive_writes_file_atomically(tmp_path, capsys):
    target = tmp_path / "eq.md"
    assert main(["derive", "--format", "markdown", "-o", str(target)]) == 0
    assert target.read_text("utf-8") == render("markdown")


def test_derive_rejects_unknown_format():
    proc = subprocess.run(
        [sys.executable, "-m", "pad_design.cli.main", "derive", "--format", "pdf"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "invalid choice" in proc.stderr


def test_derive_to_missing_directory_is_exit_2(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "pad_design.cli.main",
            "derive",
            "-o",
            str(tmp_path / "no" / "such" / "eq.md"),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert "does not exist" in proc.stderr and "Traceback" not in proc.stderr


def test_fast_path_imports_neither_sympy_nor_matplotlib():
    code = (
        "import sys, pad_design, pad_design.model, pad_design.controller, pad_design.params;"
        "from pad_design.cli.main import build_parser; build_parser();"
        "print('sympy' in sys.modules, 'matplotlib' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
