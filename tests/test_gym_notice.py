"""gfootball imports gym 0.26.2, which prints a deprecation banner; our commands drop that banner and nothing else."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from envs.football.engine import without_gym_notice

ROOT = Path(__file__).resolve().parents[1]
BANNER = "Gym has been unmaintained"


def test_lcmsp_commands_print_no_gym_banner():
    environment = {**os.environ, "PYTHONPATH": str(ROOT), "SDL_VIDEODRIVER": "offscreen"}
    result = subprocess.run([sys.executable, "-m", "lcmsp.cli", "match", "--steps", "5", "--checkpoint", "random",
                             "--json"], capture_output=True, text=True, cwd=ROOT, env=environment, timeout=120)
    assert result.returncode == 0, result.stderr
    assert '"team_0"' in result.stdout  # the match was played, so gfootball (and gym) were imported
    assert BANNER not in result.stderr and BANNER not in result.stdout
    # and gym itself still prints it, so the check above is not vacuous
    plain = subprocess.run([sys.executable, "-c", "import gym"], capture_output=True, text=True, timeout=60)
    assert BANNER in plain.stderr


def test_only_the_banner_is_dropped():
    from gym_notices.notices import notices

    banner = notices["0.26.2"]
    text = f"before\n{banner}\nafter: a real warning\n"
    assert without_gym_notice(text) == "before\nafter: a real warning\n"
