"""The ``sysid`` command line (installed as the import package ``sysid_cli``)."""
