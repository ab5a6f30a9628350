"""The `teachpad` command line as a whole."""
import subprocess
import sys

from app.cli import build_parser, main


def test_help_lists_commands():
    help_text = build_parser().format_help()  # `teachpad` alone starts the workstation, so no main([])
    assert "bench" in help_text and "serve" in help_text


def test_bench_speed_rejects_unknown_section(capsys):
    assert main(["bench", "speed", "--only", "no-such-section"]) == 2
    assert "unknown speed section" in capsys.readouterr().err


def test_console_entry_point_runs():
    done = subprocess.run([sys.executable, "-m", "app", "--help"], capture_output=True, text=True)
    assert done.returncode == 0 and "teachpad" in done.stdout
