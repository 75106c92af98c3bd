"""Package layout (metadata is in pyproject.toml).

The folders show the architecture — lcom/ (core), plugins/ (built-in
plugins), conf/ (Hydra configs) — and install as the import packages
``lcom``, ``lcom_plugins`` and ``lcom_conf``. The subpackages of plugins/ are
found here so that a new built-in plugin needs no packaging edit.
"""

from setuptools import find_namespace_packages, find_packages, setup

# Namespace discovery also lists the data-only folders (the ViLD weights/): setuptools warns about, and may drop, a data folder it does not know.
plugins = ["lcom_plugins"] + [f"lcom_plugins.{p}" for p in find_namespace_packages("plugins") if "__pycache__" not in p]
conf = ["lcom_conf"] + [f"lcom_conf.{p}" for p in find_namespace_packages("conf") if "__pycache__" not in p]
setup(
    packages=find_packages(include=["lcom", "lcom.*"]) + plugins + conf,
    package_dir={"lcom": "lcom", "lcom_plugins": "plugins", "lcom_conf": "conf"},
)
