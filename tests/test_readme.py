"""Every command the README shows under "What you can do next" runs, in order."""

import re
import shlex
import subprocess
import sys
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def _next_steps_commands() -> list[str]:
    text = README.read_text()
    section = text.split("## What you can do next", 1)[1]
    block = re.search(r"```sh\n(.*?)```", section, re.S).group(1)
    return [line.strip() for line in block.replace("\\\n", " ").splitlines() if line.strip()]


def test_the_readme_commands_run(tmp_path):
    commands = _next_steps_commands()
    assert len(commands) >= 15
    for command in commands:
        words = shlex.split(command)
        if words[0] == "mkdir":
            (tmp_path / words[-1]).mkdir(parents=True, exist_ok=True)
            continue
        if words[0] == ".venv/bin/bbmujoco":
            words = [sys.executable, "-m", "bbmujoco", *words[1:]]
        elif words[0] == ".venv/bin/python":
            words = [sys.executable, *words[1:]]
        res = subprocess.run(words, cwd=tmp_path, capture_output=True, text=True, timeout=600)
        assert res.returncode == 0, f"{command}: {res.stderr[-500:]}"
    assert (tmp_path / "runs" / "study" / "report.md").is_file()
    assert (tmp_path / "runs" / "lqg.mp4").stat().st_size > 10_000
