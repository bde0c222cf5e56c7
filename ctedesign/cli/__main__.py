"""``python -m ctedesign.cli``: the command line, as the ``ctedesign`` entry point runs it."""

from . import main

if __name__ == "__main__":
    main()
