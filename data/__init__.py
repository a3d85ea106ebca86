"""Bundled data of sysid (robots and sample logs), installed as the package ``sysid_data``."""
