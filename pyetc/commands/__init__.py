"""Sub-commands of the ``pyetc`` command line.

Each module here defines ``NAME`` (the sub-command), ``HELP`` (one line),
``add_arguments(parser)`` and ``run(args) -> int``.  :mod:`pyetc.cli` finds
them all, so a new command is a new module and nothing else.  Modules whose
name starts with an underscore are shared helpers, not commands.
"""
