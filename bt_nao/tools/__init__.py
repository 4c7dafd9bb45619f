"""The ``bt-nao`` command line and the user tools behind it (top layer: may import everything)."""
