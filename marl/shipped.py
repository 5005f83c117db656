"""Where the shipped policies are: ``<root>/<scenario>/policy.pt``, for the first root that has one.

The roots, in order:

1. the folder named by the ``LCMSP_CHECKPOINTS`` environment variable;
2. the ``checkpoints/`` folder of the source checkout the packages were
   imported from (an editable install or a clone on ``PYTHONPATH``).

A wheel does not carry the checkpoints (they are training results, not code):
after a non-editable install, point ``LCMSP_CHECKPOINTS`` at a clone's
``checkpoints/`` folder or pass an explicit path.
"""

from __future__ import annotations

import os
from pathlib import Path

CHECKPOINTS_ENV = "LCMSP_CHECKPOINTS"
_CHECKOUT = Path(__file__).resolve().parents[1] / "checkpoints"


def checkpoint_roots() -> list[Path]:
    """The folders searched for shipped policies, in order."""
    roots = []
    if os.environ.get(CHECKPOINTS_ENV):
        roots.append(Path(os.environ[CHECKPOINTS_ENV]).expanduser())
    roots.append(_CHECKOUT)
    return roots


def find_shipped_policy(scenario: str) -> Path | None:
    """The shipped ``policy.pt`` of ``scenario``, or None when no root has one."""
    for root in checkpoint_roots():
        path = root / scenario / "policy.pt"
        if path.is_file():
            return path
    return None


def shipped_policy(scenario: str) -> Path:
    """The shipped ``policy.pt`` of ``scenario``; a ValueError says where it looked and what to do."""
    path = find_shipped_policy(scenario)
    if path is None:
        looked = ", ".join(str(root / scenario / "policy.pt") for root in checkpoint_roots())
        raise ValueError(f"no shipped {scenario} policy: looked at {looked}. Set {CHECKPOINTS_ENV} to a folder "
                         f"holding {scenario}/policy.pt (a clone's checkpoints/), pass a checkpoint path, "
                         "or train one (scripts/train_football.sh, scripts/train_highway.sh)")
    return path
