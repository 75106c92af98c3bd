"""Package layout (metadata is in pyproject.toml).

The folders show the architecture — lcom/ (core), plugins/ (built-in
plugins), conf/ (Hydra configs) — and install as the import packages
``lcom``, ``lcom_plugins`` and ``lcom_conf``. The subpackages of plugins/ are
found here so that a new built-in plugin needs no packaging edit.
"""

from setuptools import find_packages, setup

plugins = ["lcom_plugins"] + [f"lcom_plugins.{p}" for p in find_packages("plugins")]
setup(
    packages=find_packages(include=["lcom", "lcom.*"]) + plugins + ["lcom_conf"],
    package_dir={"lcom": "lcom", "lcom_plugins": "plugins", "lcom_conf": "conf"},
)
