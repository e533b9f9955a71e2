"""The envmap command line (installed as the ``envmap_cli`` package)."""
