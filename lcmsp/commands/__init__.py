"""The `lcmsp` subcommands, one module each."""
