"""Clients for large language models (the ``llm`` extra for the local one)."""
