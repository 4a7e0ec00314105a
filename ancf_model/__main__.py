"""``python -m ancf_model run <mechanism> ...``: the library's command line (``ancf_model.cli``)."""
import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
