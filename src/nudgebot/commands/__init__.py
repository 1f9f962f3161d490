"""The command line: one module per ``nudgebot`` command, each with ``register(subparsers)``;
argument parsing and calls only.
"""
