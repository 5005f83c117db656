"""TALAR baseline (Pang et al. 2024; paper appendix D.3): a frozen BERT encoder and trained classification heads.

Modules: ``encoder`` (the frozen encoder), ``model`` (the heads and their file
format), ``train`` (training and alignment scoring), ``translator`` (the
``make_translator("talar", ...)`` entry point). Importing this package loads
neither torch nor transformers.
"""
