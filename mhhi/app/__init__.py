"""The application layer: the ``mhhi`` command line, the demo and the command handlers.

The one package that sees every other; nothing imports it."""
