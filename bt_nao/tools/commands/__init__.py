"""One module per ``bt-nao`` subcommand, discovered by ``bt_nao.tools.cli``.

Each module defines ``register(subparsers)``, which adds its parser and sets ``func`` to a
callable taking the parsed ``argparse.Namespace`` and returning the exit code.
"""
