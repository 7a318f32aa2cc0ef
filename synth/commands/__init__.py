"""One module per ``synth`` sub-command; each has ``add_arguments(parser)`` and ``run(args) -> int``.

A command imports the modules that do its work inside ``run``: building the parser
(``synth --help``, and every command, since the parser holds all sub-commands) then
loads none of them, and each command loads only what it uses.
"""
