import signal
import sys

# Until the command line's own handlers are in place, Ctrl-C ends quietly with 130.
signal.signal(signal.SIGINT, lambda signum, frame: sys.exit(130))

from .cli import main  # noqa: E402

sys.exit(main())
