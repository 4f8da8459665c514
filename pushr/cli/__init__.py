"""The ``pushr`` command line: ``pushr <group> <command>`` (see ``pushr --help``)."""
