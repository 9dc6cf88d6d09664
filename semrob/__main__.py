"""``python -m semrob``: the same command line as the ``semrob`` script."""

from semrob.cli import main

main()
