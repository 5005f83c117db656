"""LCMSP: language-conditioned multi-style policies."""

__version__ = "0.1.0"
