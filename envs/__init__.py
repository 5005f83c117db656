"""Environments of LCMSP-Football.

Importing :mod:`envs` registers the project's gymnasium ids; the registration
names string entry points only, so no simulator is imported until an env is
made.
"""

from envs._registration import register_envs

register_envs()
