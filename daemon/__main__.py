"""`python -m daemon`: the uav-stca command line (daemon.cli)."""

from daemon.cli import main

raise SystemExit(main())
