"""``python -m rldwa``: the same as the ``rldwa`` command."""

from rldwa.cli import main

raise SystemExit(main())
