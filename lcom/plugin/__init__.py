"""The plugin contract: the interfaces plugins implement, the hook specs, the plugin host (pluggy), the
conformance checks and the reference detector. Imports lcom.model only. Plugin authors import these
names from :mod:`lcom.api`."""
