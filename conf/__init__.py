"""Hydra configs of lcom (installed as the data package ``lcom_conf``)."""
